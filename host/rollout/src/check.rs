//! The rules a rollout obeys beyond its fields' types: the ones the JSON Schema states (ranges,
//! non-empty names) and the ones it cannot (`word` equals the events' names, events in step
//! order, no event after the last step). Reader and writer check the same.

use crate::Rollout;

/// What is wrong with a rollout: the field (a JSON path such as `events[2].t`) and what was
/// expected there.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    /// The field, as a path from the line's object (`.` for the object itself).
    pub field: String,
    /// What is wrong, saying what was expected.
    pub message: String,
}

impl Problem {
    pub(crate) fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }
}

impl std::fmt::Display for Problem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "field \"{}\": {}", self.field, self.message)
    }
}

fn number(field: &str, v: f64, positive: bool) -> Result<(), Problem> {
    let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
    if ok {
        Ok(())
    } else {
        let want = if positive { "> 0" } else { ">= 0" };
        Err(Problem::new(
            field,
            format!("is {v}, expected a number {want}"),
        ))
    }
}

fn events(r: &Rollout) -> Result<(), Problem> {
    let mut last = 0;
    for (i, e) in r.events.iter().enumerate() {
        let at = |f: &str| format!("events[{i}].{f}");
        if e.t == 0 {
            return Err(Problem::new(
                at("t"),
                "is 0, expected an integer >= 1 (the 1-based step that caused the event)",
            ));
        }
        if e.t < last {
            return Err(Problem::new(
                at("t"),
                format!("is {}, expected >= {last} (the events in step order)", e.t),
            ));
        }
        if let Some(steps) = r.steps
            && e.t > steps
        {
            return Err(Problem::new(
                at("t"),
                format!("is {}, expected <= {steps} (\"steps\")", e.t),
            ));
        }
        last = e.t;
        if e.event.is_empty() {
            return Err(Problem::new(
                at("event"),
                "is empty, expected an event name",
            ));
        }
        if let Some(s) = e.time_s {
            number(&at("time_s"), s, false)?;
        }
    }
    if !r.word.iter().eq(r.events.iter().map(|e| &e.event)) {
        let names: Vec<&str> = r.events.iter().map(|e| e.event.as_str()).collect();
        return Err(Problem::new(
            "word",
            format!(
                "is {:?}, expected the events' names in order, {names:?}",
                r.word
            ),
        ));
    }
    Ok(())
}

fn media(r: &Rollout) -> Result<(), Problem> {
    if r.video.as_deref() == Some("") {
        return Err(Problem::new("video", "is empty, expected a file name"));
    }
    if let Some(fps) = r.fps {
        number("fps", fps, true)?;
    }
    if let Some(f) = &r.frames {
        number("frames.fps", f.fps, true)?;
        if f.files.is_empty() {
            return Err(Problem::new(
                "frames.files",
                "is empty, expected at least one image file",
            ));
        }
        if let Some(i) = f.files.iter().position(String::is_empty) {
            return Err(Problem::new(
                format!("frames.files[{i}]"),
                "is empty, expected a file name",
            ));
        }
    }
    Ok(())
}

/// Checks `r` by the format's rules.
///
/// # Errors
/// The first [`Problem`] found.
pub(crate) fn check(r: &Rollout) -> Result<(), Problem> {
    events(r)?;
    media(r)?;
    if let Some(h) = &r.hidden
        && !h.ret.is_finite()
    {
        return Err(Problem::new(
            "hidden.return",
            format!("is {}, expected a finite number", h.ret),
        ));
    }
    if let Some(v) = r.env_return
        && !v.is_finite()
    {
        return Err(Problem::new(
            "env_return",
            format!("is {v}, expected a finite number"),
        ));
    }
    Ok(())
}
