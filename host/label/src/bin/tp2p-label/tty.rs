//! The terminal front end (placeholder).
use tp2p_label::rollouts::RolloutSet;
use tp2p_label::{Session, Status};

pub(crate) fn run(
    session: &mut Session,
    _set: &RolloutSet,
    _annotator: &str,
) -> anyhow::Result<Status> {
    Ok(session.status())
}
