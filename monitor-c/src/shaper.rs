//! Reward shaping from the monitor's steps (Def. 4.7, or potential-based): `tp2p_monitor::RewardShaper`.

use ::tp2p_monitor::{EpisodeEnd, RewardShaper, Step};

use crate::storage::{self, tp2p_shaper};
use crate::{EpisodeEndCode, tp2p_episode_end, tp2p_reward, tp2p_status, tp2p_step};

/// Sets `shaper` to Def. 4.7: shaping `+r_p` when a step advanced, `-r_c` when it deviated, 0
/// for ε. Use it when the monitor's task is the objective. Returns `TP2P_OK`, `TP2P_ERR_NULL`,
/// or `TP2P_ERR_BAD_BONUS` (unless both are finite and >= 0; then `shaper` is not set up).
///
/// # Safety
/// `shaper` is NULL or points to writable `tp2p_shaper` storage.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_shaper_paper(
    shaper: *mut tp2p_shaper,
    r_p: f64,
    r_c: f64,
) -> tp2p_status {
    // SAFETY: the caller's contract.
    unsafe { set(shaper, RewardShaper::paper(r_p, r_c)) }
}

/// Sets `shaper` to potential-based shaping `gamma * Phi(k') - Phi(k)`, `Phi(k) = scale * k / n`
/// (Ng, Harada & Russell 1999), which keeps the optimal policies of the environment reward; `gamma`
/// must be the learner's discount. Returns `TP2P_OK`, `TP2P_ERR_NULL`, `TP2P_ERR_BAD_GAMMA`
/// (unless 0 < gamma <= 1) or `TP2P_ERR_BAD_SCALE` (not finite).
///
/// # Safety
/// `shaper` is NULL or points to writable `tp2p_shaper` storage.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_shaper_potential(
    shaper: *mut tp2p_shaper,
    gamma: f64,
    scale: f64,
) -> tp2p_status {
    // SAFETY: the caller's contract.
    unsafe { set(shaper, RewardShaper::potential(gamma, scale)) }
}

/// # Safety
/// `shaper` is NULL or writable `tp2p_shaper` storage.
unsafe fn set(
    shaper: *mut tp2p_shaper,
    made: Result<RewardShaper, ::tp2p_monitor::ShapeError>,
) -> tp2p_status {
    if shaper.is_null() {
        return tp2p_status::TP2P_ERR_NULL;
    }
    let (value, status) = match made {
        Ok(s) => (Some(s), tp2p_status::TP2P_OK),
        Err(e) => (None, e.into()),
    };
    // SAFETY: non-NULL and writable (the caller's contract).
    unsafe { storage::set_shaper(shaper, value) };
    status
}

/// The shaped reward for one step of a monitor whose task has `n` events
/// (`tp2p_monitor_len`): `env` as given, and the shaping term. `end` says whether the episode
/// ended with this step (the potential rule takes `Phi = 0` only at `TP2P_EPISODE_TERMINATED`).
/// The shaping term is NaN if `shaper` or `step` is NULL, the shaper is not set up, or
/// `step->kind` or `end` is not one of its enum's values: never a silent 0.
///
/// # Safety
/// `shaper` is NULL or a `tp2p_shaper`; `step` is NULL or points to a readable `tp2p_step`.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn tp2p_shaper_reward(
    shaper: *const tp2p_shaper,
    env: f64,
    step: *const tp2p_step,
    n: u16,
    end: EpisodeEndCode,
) -> tp2p_reward {
    let nan = tp2p_reward {
        env,
        shaping: f64::NAN,
    };
    // SAFETY: the caller's contract.
    let Ok(shaper) = (unsafe { storage::shaper(shaper) }) else {
        return nan;
    };
    // SAFETY: the caller's contract; `tp2p_step` has no invalid bit patterns (its kind is a
    // `uint8_t`, checked below).
    let Some(step) = (unsafe { step.as_ref() }) else {
        return nan;
    };
    let (Some(kind), Some(end)) = (step.kind.kind(), end.end()) else {
        return nan;
    };
    let step = Step {
        kind,
        from: step.from,
        to: step.to,
    };
    let r = shaper.reward(env, &step, n, end);
    tp2p_reward {
        env: r.env,
        shaping: r.shaping,
    }
}

/// Gymnasium's two flags as one value: `TP2P_EPISODE_TERMINATED` if `terminated` (it wins when
/// both are set: the state is terminal whatever the clock says), else `TP2P_EPISODE_TRUNCATED`
/// if `truncated`, else `TP2P_EPISODE_RUNNING`.
#[unsafe(no_mangle)]
pub extern "C" fn tp2p_episode_end_from_flags(
    terminated: bool,
    truncated: bool,
) -> tp2p_episode_end {
    match EpisodeEnd::from_flags(terminated, truncated) {
        EpisodeEnd::Running => tp2p_episode_end::TP2P_EPISODE_RUNNING,
        EpisodeEnd::Terminated => tp2p_episode_end::TP2P_EPISODE_TERMINATED,
        EpisodeEnd::Truncated => tp2p_episode_end::TP2P_EPISODE_TRUNCATED,
    }
}

impl EpisodeEndCode {
    /// The end this code stands for, or `None` for a value C made up.
    const fn end(self) -> Option<EpisodeEnd> {
        match self.0 {
            0 => Some(EpisodeEnd::Running),
            1 => Some(EpisodeEnd::Terminated),
            2 => Some(EpisodeEnd::Truncated),
            _ => None,
        }
    }
}
