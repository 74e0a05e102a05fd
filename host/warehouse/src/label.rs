//! The labeling function L and the hidden ground truth of the ordered task.
//!
//! L maps a step `(s, a, s')` to at most one event, the paper's labeling of a behaviour into its
//! word (TP2P step 2: each behaviour → its word of events, ε removed; `None` is ε). Events are
//! edge-triggered on state predicates, so standing still with the key is not "pick up the key"
//! again. One Minigrid step changes at most one of (what is carried, where the key or box lies,
//! the door, which side of the wall the agent is on), so two events never happen in one step;
//! [`Warehouse::label`] checks them in [`Event`] order and debug builds assert there is one.
//!
//! The ground truth is the reference's `stage` in `0..=6`: the number of the ordered task's
//! sub-tasks done, in order (pick up the key, open the door, enter room 2, close the door, drop
//! the key, pick up the box). It is a function of state invariants that rises at most one level
//! per step and falls to the highest invariant still true, so undoing a sub-task undoes the
//! credit for it.

use serde::{Deserialize, Serialize};

use super::{DoorState, Item, Place, State, Warehouse};

/// The events a person watching the warehouse would notice.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u8)]
pub enum Event {
    /// The agent picked up the key.
    PickupKey = 0,
    /// The door opened (the first time this also unlocks it).
    OpenDoor = 1,
    /// The door closed.
    CloseDoor = 2,
    /// The agent put the key down.
    DropKey = 3,
    /// The agent picked up the box (right or wrong time alike; the ground truth tells).
    PickupBox = 4,
    /// The agent stepped from the doorway into room 2.
    EnterRoom2 = 5,
    /// The agent stepped from room 2 into the doorway.
    LeaveRoom2 = 6,
    /// The agent put the box down (only with `WrongPickup::Continue`).
    DropBox = 7,
    /// The agent toggled the box, which destroys it (Minigrid's `Box.toggle`).
    DestroyBox = 8,
}

/// Names of all events, indexed by `Event as u8`: the vocabulary of the warehouse's words.
pub const EVENTS: [&str; 9] = [
    "pickup_key",
    "open_door",
    "close_door",
    "drop_key",
    "pickup_box",
    "enter_room2",
    "leave_room2",
    "drop_box",
    "destroy_box",
];

/// The true ordered task as events (the paper's σ for the warehouse). Passing through the door
/// has no event of its own here: closing the door *from room 2* is what the ground truth counts.
pub const TRUE_TASK: [Event; 5] = [
    Event::PickupKey,
    Event::OpenDoor,
    Event::CloseDoor,
    Event::DropKey,
    Event::PickupBox,
];

/// What each ground-truth stage means: `STAGE_NAMES[k]` is the last sub-task done at stage `k`.
pub const STAGE_NAMES: [&str; 7] = [
    "start",
    "key picked up",
    "door open, key in hand",
    "in room 2, door open, key in hand",
    "door closed from room 2, key in hand",
    "key dropped in room 2, door closed",
    "box picked up: task done",
];

impl Event {
    /// All events, in index order.
    pub const ALL: [Self; 9] = [
        Self::PickupKey,
        Self::OpenDoor,
        Self::CloseDoor,
        Self::DropKey,
        Self::PickupBox,
        Self::EnterRoom2,
        Self::LeaveRoom2,
        Self::DropBox,
        Self::DestroyBox,
    ];

    /// The event's name in [`EVENTS`].
    pub const fn name(self) -> &'static str {
        EVENTS[self as usize]
    }

    /// Index into [`EVENTS`].
    pub const fn index(self) -> u8 {
        self as u8
    }

    /// Whether the event is one of [`TRUE_TASK`]'s.
    pub fn in_true_task(self) -> bool {
        TRUE_TASK.contains(&self)
    }
}

impl std::fmt::Display for Event {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Warehouse {
    /// The labeling function L: the event the step `prev --action--> next` shows, if any.
    ///
    /// Depends only on the two states (the action is accepted so callers can pass the step as
    /// they have it). Meant for consecutive states; for others it reports the first change in
    /// [`Event`] order.
    pub fn label(&self, prev: &State, _action: super::Action, next: &State) -> Option<Event> {
        let in_room2 = |s: &State| self.room_of(s.agent.x) == 2;
        let open = |s: &State| s.door == DoorState::Open;
        let events = [
            (prev.key != Place::Carried && next.key == Place::Carried).then_some(Event::PickupKey),
            (!open(prev) && open(next)).then_some(Event::OpenDoor),
            (open(prev) && !open(next)).then_some(Event::CloseDoor),
            (prev.key == Place::Carried && next.key != Place::Carried).then_some(Event::DropKey),
            (prev.box_place != Place::Carried && next.box_place == Place::Carried)
                .then_some(Event::PickupBox),
            (!in_room2(prev) && in_room2(next)).then_some(Event::EnterRoom2),
            (in_room2(prev) && !in_room2(next)).then_some(Event::LeaveRoom2),
            (prev.box_place == Place::Carried && matches!(next.box_place, Place::Floor(_)))
                .then_some(Event::DropBox),
            (matches!(prev.box_place, Place::Floor(_)) && next.box_place == Place::Gone)
                .then_some(Event::DestroyBox),
        ];
        let mut found = events.into_iter().flatten();
        let first = found.next();
        debug_assert!(
            prev.step_count.abs_diff(next.step_count) != 1 || found.next().is_none(),
            "two events in one step: {prev:?} -> {next:?}"
        );
        first
    }

    /// Hidden ground truth: how many sub-tasks of the true ordered task are done, in order
    /// (0..=6, see [`STAGE_NAMES`]).
    pub fn stage(&self, s: &State) -> u8 {
        s.stage
    }

    /// Whether the true ordered task was completed (the box picked up at stage 5).
    pub fn task_done(&self, s: &State) -> bool {
        s.stage == 6
    }

    /// The reference's `_invariants`: `inv[k]` holds when the state shows sub-tasks 1..=k done.
    pub(crate) fn invariants(&self, s: &State) -> [bool; 6] {
        let carrying_key = s.carrying() == Some(Item::Key);
        let in_room2 = self.room_of(s.agent.x) == 2;
        let open = s.door == DoorState::Open;
        let closed = s.door == DoorState::Closed;
        let key_on_floor_r2 = matches!(s.key, Place::Floor(p) if p.x > self.split());
        [
            true,
            carrying_key,
            carrying_key && open,
            carrying_key && in_room2 && open,
            carrying_key && in_room2 && closed,
            key_on_floor_r2 && in_room2 && closed && s.carrying().is_none(),
        ]
    }

    /// The reference's `_update_stage`: the highest invariant that holds, at most one above the
    /// previous stage.
    pub(crate) fn next_stage(&self, prev_stage: u8, next: &State) -> u8 {
        let inv = self.invariants(next);
        let top = usize::from(prev_stage.saturating_add(1).min(5));
        (0..=top)
            .rev()
            .find(|&k| inv[k])
            .and_then(|k| u8::try_from(k).ok())
            .unwrap_or(0)
    }
}
