//! # tp2p-warehouse
//!
//! The warehouse case study: a Minigrid-faithful two-room gridworld, its labeling function, its
//! hidden ground truth, and the record format of its episodes ([`record`]).
//!
//! ```
//! use tp2p_warehouse::{Action, Event, Warehouse};
//! let env = Warehouse::fixed();
//! let s = env.reset();
//! let t = env.step(&s, Action::Forward);
//! assert_eq!(env.label(&s, Action::Forward, &t.state), None::<Event>); // walking is ε
//! assert_eq!(env.observe(&t.state).image.len(), 7 * 7 * 3);
//! ```
//!
//! The paper's case study (Smith & Wang, *Human Feedback Guided RL for Unknown Temporal Tasks via
//! WFA*, `MoFA` workshop at ICML 2025) is a Minigrid warehouse: pick up the key, unlock and open
//! the door, pass through, close the door from the other side, drop the key, pick up the box. This
//! module is that task in Rust with Minigrid 3.2's rules copied exactly, so a trace replayed here
//! and in the real library gives the same observation bytes, rewards and episode ends (checked by
//! `host/warehouse/tests/warehouse_minigrid.rs` against `host/warehouse/tests/minigrid/warehouse_minigrid.py`).
//!
//! - [`Warehouse`] is the static part (grid size, wall with one locked door, initial layout,
//!   `max_steps`); [`State`] is everything that changes, small and hashable for planners.
//!   [`Warehouse::step`] is pure: `(state, action) -> Transition`.
//! - Layouts: [`Warehouse::from_seed`] draws the same layout as the Python reference's
//!   `env.reset(seed=seed)`, by reproducing `NumPy`'s generator bit for bit ([`numpy_rng`]).
//! - [`Warehouse::observe`] is Minigrid's partial view: 7×7×3 `(object, colour, state)` indices,
//!   egocentric, with the occlusion mask of `Grid.process_vis`, plus the direction.
//! - [`label`](Warehouse::label) is the paper's labeling function L (behaviour → word of events),
//!   edge-triggered; [`Warehouse::stage`] is the hidden ground truth of the ordered task.
//! - [`SlipWarehouse`] is the stochastic variant for the RL branch.
//!
//! Choices the paper does not state (grid 11×6, `max_steps = 10·w·h`, six actions by default,
//! the stage invariants, a wrong box pickup ends the episode) follow the reference file's
//! ASSUMPTIONs.

mod label;
pub mod numpy_rng;
mod obs;
pub mod record;
mod slip;

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

pub use label::{EVENTS, Event, STAGE_NAMES, TRUE_TASK};
pub use obs::{Observation, VIEW};
pub use slip::SlipWarehouse;

use numpy_rng::NumpyRng;

/// Minigrid's actions, with Minigrid's indices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u8)]
pub enum Action {
    /// Turn left (counter-clockwise).
    Left = 0,
    /// Turn right (clockwise).
    Right = 1,
    /// Move one cell forward if the cell in front is empty or an open door.
    Forward = 2,
    /// Pick up the key or box in front, if the hands are empty.
    Pickup = 3,
    /// Drop the carried object onto the cell in front, if that cell is empty (never a door).
    Drop = 4,
    /// Toggle the object in front: open/close/unlock a door, or destroy a box.
    Toggle = 5,
    /// No-op (Minigrid's `done`; outside the paper's six actions).
    Done = 6,
}

impl Action {
    /// All seven Minigrid actions, in index order.
    pub const ALL: [Self; 7] = [
        Self::Left,
        Self::Right,
        Self::Forward,
        Self::Pickup,
        Self::Drop,
        Self::Toggle,
        Self::Done,
    ];
    /// The paper's six actions (Minigrid's without `done`), the default action space.
    pub const PAPER: [Self; 6] = [
        Self::Left,
        Self::Right,
        Self::Forward,
        Self::Pickup,
        Self::Drop,
        Self::Toggle,
    ];

    /// Minigrid's index of the action.
    pub const fn index(self) -> u8 {
        self as u8
    }

    /// The action with Minigrid's index `i`.
    pub fn from_index(i: u8) -> Option<Self> {
        Self::ALL.get(usize::from(i)).copied()
    }

    /// Lower-case name, as Minigrid's `Actions` enum spells it.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Left => "left",
            Self::Right => "right",
            Self::Forward => "forward",
            Self::Pickup => "pickup",
            Self::Drop => "drop",
            Self::Toggle => "toggle",
            Self::Done => "done",
        }
    }
}

impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An action name that is not one of Minigrid's.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown action `{0}` (expected left, right, forward, pickup, drop, toggle or done)")]
pub struct UnknownAction(pub String);

impl FromStr for Action {
    type Err = UnknownAction;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| UnknownAction(s.to_owned()))
    }
}

/// The agent's heading, with Minigrid's indices (`DIR_TO_VEC`): x grows to the right, y downward.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u8)]
pub enum Dir {
    /// +x.
    Right = 0,
    /// +y.
    Down = 1,
    /// −x.
    Left = 2,
    /// −y.
    Up = 3,
}

impl Dir {
    /// All four, in index order.
    pub const ALL: [Self; 4] = [Self::Right, Self::Down, Self::Left, Self::Up];

    /// The direction with Minigrid's index `i % 4`.
    pub const fn from_index(i: u8) -> Self {
        match i % 4 {
            0 => Self::Right,
            1 => Self::Down,
            2 => Self::Left,
            _ => Self::Up,
        }
    }

    /// Minigrid's index.
    pub const fn index(self) -> u8 {
        self as u8
    }

    /// The unit vector `(dx, dy)`.
    pub const fn vec(self) -> (i32, i32) {
        match self {
            Self::Right => (1, 0),
            Self::Down => (0, 1),
            Self::Left => (-1, 0),
            Self::Up => (0, -1),
        }
    }

    /// Turned counter-clockwise (Minigrid's `left`).
    #[must_use]
    pub const fn left(self) -> Self {
        Self::from_index(self.index() + 3)
    }

    /// Turned clockwise (Minigrid's `right`).
    #[must_use]
    pub const fn right(self) -> Self {
        Self::from_index(self.index() + 1)
    }
}

/// Minigrid's colours, with its indices (`COLOR_TO_IDX`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u8)]
pub enum Color {
    /// 0.
    Red = 0,
    /// 1.
    Green = 1,
    /// 2.
    Blue = 2,
    /// 3.
    Purple = 3,
    /// 4.
    Yellow = 4,
    /// 5 (walls).
    Grey = 5,
}

impl Color {
    /// Minigrid's index.
    pub const fn index(self) -> u8 {
        self as u8
    }

    /// First letter, upper case, as Minigrid's `pprint_grid` prints it.
    const fn letter(self) -> char {
        match self {
            Self::Red => 'R',
            Self::Green | Self::Grey => 'G',
            Self::Blue => 'B',
            Self::Purple => 'P',
            Self::Yellow => 'Y',
        }
    }
}

/// Which layout an episode uses: the built-in one, or one drawn from a seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LayoutChoice {
    /// [`Warehouse::fixed`].
    Fixed,
    /// [`Warehouse::from_seed`].
    Seeded,
}

impl LayoutChoice {
    /// The environment: [`Warehouse::fixed`], or [`Warehouse::from_seed`] with `seed`.
    pub fn build(self, seed: u64) -> Warehouse {
        match self {
            Self::Fixed => Warehouse::fixed(),
            Self::Seeded => Warehouse::from_seed(seed),
        }
    }

    /// Its name (`fixed` or `seeded`).
    pub const fn name(self) -> &'static str {
        match self {
            Self::Fixed => "fixed",
            Self::Seeded => "seeded",
        }
    }
}

/// A grid cell, `x` to the right and `y` downward from the top-left corner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Pos {
    /// Column.
    pub x: u8,
    /// Row.
    pub y: u8,
}

impl Pos {
    /// The cell `(x, y)`.
    pub const fn new(x: u8, y: u8) -> Self {
        Self { x, y }
    }
}

/// The door: locked until toggled with the key; once unlocked it never locks again.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DoorState {
    /// Closed and locked (Minigrid state index 2).
    Locked,
    /// Closed, unlocked (index 1).
    Closed,
    /// Open (index 0): passable and see-through.
    Open,
}

/// Where a movable object (the key or the box) is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Place {
    /// Lying on this cell.
    Floor(Pos),
    /// In the agent's hands.
    Carried,
    /// Destroyed (a toggled box is replaced by its contents, here nothing).
    Gone,
}

/// What a wrong box pickup (before the ordered task's first five steps are done) does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum WrongPickup {
    /// End the episode with reward 0 (the reference's default).
    #[default]
    Terminate,
    /// Keep going: the agent now carries the box and may drop it again.
    Continue,
}

/// Parameters of the task that are not the layout.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Config {
    /// Grid width including the outer walls (at least 7).
    pub width: u8,
    /// Grid height including the outer walls (at least 4).
    pub height: u8,
    /// Episode length limit: truncated once `step_count >= max_steps`.
    pub max_steps: u32,
    /// What a box pickup with the task unfinished does.
    pub wrong_pickup: WrongPickup,
    /// Colour of the key and of the door it opens.
    pub key_color: Color,
    /// Colour of the box.
    pub box_color: Color,
}

impl Config {
    /// The reference's defaults for a `width × height` grid: `max_steps = 10·w·h`, a wrong
    /// pickup terminates, yellow key and door, purple box.
    pub fn with_size(width: u8, height: u8) -> Self {
        Self {
            width,
            height,
            max_steps: 10 * u32::from(width) * u32::from(height),
            wrong_pickup: WrongPickup::Terminate,
            key_color: Color::Yellow,
            box_color: Color::Purple,
        }
    }
}

impl Default for Config {
    /// 11×6, `max_steps` 660 (the reference's ASSUMPTIONs).
    fn default() -> Self {
        Self::with_size(11, 6)
    }
}

/// The initial placement of everything that moves, plus the door row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Layout {
    /// Row of the door in the splitting wall (the wall is column `width / 2`).
    pub door_y: u8,
    /// The key, in room 1 (left of the wall).
    pub key: Pos,
    /// The box, in room 2 (right of the wall), not right behind the door.
    #[serde(rename = "box")]
    pub box_pos: Pos,
    /// The agent's start, in room 1.
    pub agent: Pos,
    /// The agent's start heading.
    pub dir: Dir,
}

/// A layout or configuration that breaks the task's rules.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum WarehouseError {
    /// The grid is too small or too large.
    #[error("grid {width}x{height}: expected width 7..=64 and height 4..=64")]
    Size {
        /// Given width.
        width: u8,
        /// Given height.
        height: u8,
    },
    /// `max_steps` is 0.
    #[error("max_steps must be at least 1")]
    MaxSteps,
    /// A layout field is outside the region the rules allow.
    #[error("layout field `{field}` = {value}: expected {expected}")]
    Layout {
        /// The field (`door_y`, `key`, `box`, `agent`).
        field: &'static str,
        /// Its value, printed.
        value: String,
        /// What was expected.
        expected: String,
    },
    /// The slip probability is not in `[0, 1]`.
    #[error("slip probability {0}: expected a number in [0, 1]")]
    Slip(f64),
}

/// Everything that changes during an episode. Small, `Copy` and hashable for planners.
///
/// `stage` is part of the state because the ground truth is path-dependent (it rises at most one
/// level per step), and the success reward depends on it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct State {
    /// Agent cell.
    pub agent: Pos,
    /// Agent heading.
    pub dir: Dir,
    /// The door.
    pub door: DoorState,
    /// The key.
    pub key: Place,
    /// The box.
    #[serde(rename = "box")]
    pub box_place: Place,
    /// Steps taken in this episode.
    pub step_count: u32,
    /// Hidden ground truth, 0..=6 (see [`Warehouse::stage`]).
    pub stage: u8,
}

impl State {
    /// The carried object, if any.
    pub fn carrying(&self) -> Option<Item> {
        if self.key == Place::Carried {
            Some(Item::Key)
        } else if self.box_place == Place::Carried {
            Some(Item::Box)
        } else {
            None
        }
    }
}

/// The two movable objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Item {
    /// The key.
    Key,
    /// The box.
    Box,
}

/// The outcome of one step (gymnasium's `(obs, reward, terminated, truncated)` without the obs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Transition {
    /// The next state.
    pub state: State,
    /// Minigrid's reward: `1 − 0.9·step_count/max_steps` on success, else 0.
    pub reward: f64,
    /// The episode ended (success, or a wrong box pickup with [`WrongPickup::Terminate`]).
    pub terminated: bool,
    /// The step limit was reached (`step_count >= max_steps`).
    pub truncated: bool,
}

/// What occupies a cell, as Minigrid's grid would hold it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Cell {
    Empty,
    Wall,
    Door(DoorState),
    Key,
    Box,
}

impl Cell {
    /// `WorldObj.can_overlap` (and `None`): the agent may stand here.
    const fn passable(self) -> bool {
        matches!(self, Self::Empty | Self::Door(DoorState::Open))
    }
}

/// The warehouse: the static grid, its configuration and the initial layout.
///
/// Deserializing checks the layout as [`Warehouse::new`] does.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "WarehouseSpec")]
pub struct Warehouse {
    config: Config,
    layout: Layout,
}

/// Unchecked serde form of [`Warehouse`].
#[derive(Deserialize)]
struct WarehouseSpec {
    config: Config,
    layout: Layout,
}

impl TryFrom<WarehouseSpec> for Warehouse {
    type Error = WarehouseError;
    fn try_from(spec: WarehouseSpec) -> Result<Self, Self::Error> {
        Self::new(spec.config, spec.layout)
    }
}

impl Default for Warehouse {
    /// [`Warehouse::fixed`].
    fn default() -> Self {
        Self::fixed()
    }
}

impl Warehouse {
    /// The built-in layout (the paper's exact layout is not public; this one is ours): 11×6,
    /// door at row 2, key at (2, 3), box at (8, 3), agent at (1, 1) facing right.
    pub fn fixed() -> Self {
        Self {
            config: Config::default(),
            layout: Layout {
                door_y: 2,
                key: Pos::new(2, 3),
                box_pos: Pos::new(8, 3),
                agent: Pos::new(1, 1),
                dir: Dir::Right,
            },
        }
    }

    /// The default 11×6 task with the layout the reference draws for `env.reset(seed=seed)`.
    pub fn from_seed(seed: u64) -> Self {
        let config = Config::default();
        let layout = Self::generate(&config, seed);
        Self { config, layout }
    }

    /// A task of any valid configuration with the layout drawn from `seed`.
    ///
    /// # Errors
    /// [`WarehouseError`] if the configuration is invalid.
    pub fn from_config_seed(config: Config, seed: u64) -> Result<Self, WarehouseError> {
        Self::check_config(&config)?;
        let layout = Self::generate(&config, seed);
        Ok(Self { config, layout })
    }

    /// A task with an explicit layout (e.g. one dumped by the Python reference).
    ///
    /// # Errors
    /// [`WarehouseError`] if the configuration is invalid or the layout breaks the rules: door
    /// in `1..height-1`, key in room 1, box in room 2 but not right behind the door, agent in
    /// room 1 and not on the key.
    pub fn new(config: Config, layout: Layout) -> Result<Self, WarehouseError> {
        Self::check_config(&config)?;
        let (w, h) = (config.width, config.height);
        let split = w / 2;
        let bad = |field, value: String, expected: String| {
            Err(WarehouseError::Layout {
                field,
                value,
                expected,
            })
        };
        if !(1..h - 1).contains(&layout.door_y) {
            return bad(
                "door_y",
                layout.door_y.to_string(),
                format!("a row in 1..{}", h - 1),
            );
        }
        let room1 = |p: Pos| (1..split).contains(&p.x) && (1..h - 1).contains(&p.y);
        let room2 = |p: Pos| (split + 1..w - 1).contains(&p.x) && (1..h - 1).contains(&p.y);
        let show = |p: Pos| format!("({}, {})", p.x, p.y);
        if !room1(layout.key) {
            return bad(
                "key",
                show(layout.key),
                format!("a cell with x in 1..{split}, y in 1..{}", h - 1),
            );
        }
        if !room2(layout.box_pos) || layout.box_pos == Pos::new(split + 1, layout.door_y) {
            return bad(
                "box",
                show(layout.box_pos),
                format!(
                    "a cell with x in {}..{}, y in 1..{}, not ({}, {}) behind the door",
                    split + 1,
                    w - 1,
                    h - 1,
                    split + 1,
                    layout.door_y
                ),
            );
        }
        if !room1(layout.agent) || layout.agent == layout.key {
            return bad(
                "agent",
                show(layout.agent),
                format!("a free cell with x in 1..{split}, y in 1..{}", h - 1),
            );
        }
        Ok(Self { config, layout })
    }

    fn check_config(config: &Config) -> Result<(), WarehouseError> {
        if !(7..=64).contains(&config.width) || !(4..=64).contains(&config.height) {
            return Err(WarehouseError::Size {
                width: config.width,
                height: config.height,
            });
        }
        if config.max_steps == 0 {
            return Err(WarehouseError::MaxSteps);
        }
        Ok(())
    }

    /// The reference's `_gen_grid` with gymnasium's `np_random` seeded by `seed`, call for call:
    /// door row, then `place_obj` for the key and the box (rejection sampling), then
    /// `place_agent` until the agent faces nothing or a wall.
    fn generate(config: &Config, seed: u64) -> Layout {
        let (w, h) = (i64::from(config.width), i64::from(config.height));
        let split = w / 2;
        let mut rng = NumpyRng::new(seed);
        // Values are drawn inside the grid, so the casts to u8 cannot truncate.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let mut draw = |lo: i64, hi: i64| rng.integers(lo, hi) as u8;
        let door_y = draw(1, h - 1);
        // place_obj(top, size): x in [top.x, min(top.x + size.x, w)), likewise y.
        let key = Pos::new(draw(1, split), draw(1, h - 1));
        let box_pos = loop {
            let p = Pos::new(draw(split + 1, w - 1), draw(1, h - 1));
            #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
            if p != Pos::new(split as u8 + 1, door_y) {
                break p;
            }
        };
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let door = Pos::new(split as u8, door_y);
        loop {
            let agent = loop {
                let p = Pos::new(draw(1, split), draw(1, h - 1));
                if p != key {
                    break p;
                }
            };
            let dir = Dir::from_index(draw(0, 4));
            let front = step_pos(agent, dir);
            // Room 1 holds only the key, the walls and (at the split) the door.
            if front != key && front != door {
                return Layout {
                    door_y,
                    key,
                    box_pos,
                    agent,
                    dir,
                };
            }
        }
    }

    /// The configuration.
    pub fn config(&self) -> &Config {
        &self.config
    }

    /// The initial layout.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Grid width.
    pub fn width(&self) -> u8 {
        self.config.width
    }

    /// Grid height.
    pub fn height(&self) -> u8 {
        self.config.height
    }

    /// Column of the splitting wall (`width / 2`); room 1 is left of it, room 2 right.
    pub fn split(&self) -> u8 {
        self.config.width / 2
    }

    /// The door cell.
    pub fn door_pos(&self) -> Pos {
        Pos::new(self.split(), self.layout.door_y)
    }

    /// Episode length limit.
    pub fn max_steps(&self) -> u32 {
        self.config.max_steps
    }

    /// Room of a column: 1 left of the wall, 2 right of it, 0 the doorway.
    pub fn room_of(&self, x: u8) -> u8 {
        match x.cmp(&self.split()) {
            std::cmp::Ordering::Less => 1,
            std::cmp::Ordering::Greater => 2,
            std::cmp::Ordering::Equal => 0,
        }
    }

    /// The start state (Minigrid's `reset`): layout positions, door locked, hands empty.
    pub fn reset(&self) -> State {
        State {
            agent: self.layout.agent,
            dir: self.layout.dir,
            door: DoorState::Locked,
            key: Place::Floor(self.layout.key),
            box_place: Place::Floor(self.layout.box_pos),
            step_count: 0,
            stage: 0,
        }
    }

    /// What occupies `(x, y)` in state `s`; outside the grid is wall (as `Grid.slice` fills it).
    pub(crate) fn cell(&self, s: &State, x: i32, y: i32) -> Cell {
        let (width, height) = (i32::from(self.width()), i32::from(self.height()));
        if x <= 0 || y <= 0 || x >= width - 1 || y >= height - 1 {
            return Cell::Wall;
        }
        // In bounds, so the casts are exact.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let p = Pos::new(x as u8, y as u8);
        if p.x == self.split() {
            return if p.y == self.layout.door_y {
                Cell::Door(s.door)
            } else {
                Cell::Wall
            };
        }
        if s.key == Place::Floor(p) {
            Cell::Key
        } else if s.box_place == Place::Floor(p) {
            Cell::Box
        } else {
            Cell::Empty
        }
    }

    /// One step of Minigrid's `MiniGridEnv.step` followed by the reference's task logic.
    ///
    /// Pure and deterministic. Stepping a finished episode keeps applying the rules (as
    /// gymnasium does if asked); callers stop at `terminated || truncated`.
    pub fn step(&self, s: &State, a: Action) -> Transition {
        let mut n = *s;
        n.step_count = s.step_count.saturating_add(1);
        let front = step_pos(s.agent, s.dir);
        let fx = i32::from(front.x);
        let fy = i32::from(front.y);
        let cell = self.cell(s, fx, fy);
        let carrying = s.carrying();
        let box_in_front = cell == Cell::Box && carrying.is_none();
        match a {
            Action::Left => n.dir = s.dir.left(),
            Action::Right => n.dir = s.dir.right(),
            Action::Forward => {
                if cell.passable() {
                    n.agent = front;
                }
            }
            Action::Pickup => {
                if carrying.is_none() {
                    match cell {
                        Cell::Key => n.key = Place::Carried,
                        Cell::Box => n.box_place = Place::Carried,
                        _ => {}
                    }
                }
            }
            Action::Drop => {
                if cell == Cell::Empty {
                    match carrying {
                        Some(Item::Key) => n.key = Place::Floor(front),
                        Some(Item::Box) => n.box_place = Place::Floor(front),
                        None => {}
                    }
                }
            }
            Action::Toggle => match cell {
                // The door's colour is the key's, so carrying the key is carrying "a key of
                // its colour" (Door.toggle).
                Cell::Door(DoorState::Locked) => {
                    if carrying == Some(Item::Key) {
                        n.door = DoorState::Open;
                    }
                }
                Cell::Door(DoorState::Closed) => n.door = DoorState::Open,
                Cell::Door(DoorState::Open) => n.door = DoorState::Closed,
                // Box.toggle: the box is replaced by its contents (none).
                Cell::Box => n.box_place = Place::Gone,
                Cell::Empty | Cell::Wall | Cell::Key => {}
            },
            Action::Done => {}
        }
        let truncated = n.step_count >= self.config.max_steps;
        let mut reward = 0.0;
        let mut terminated = false;
        if a == Action::Pickup && box_in_front && n.box_place == Place::Carried {
            if s.stage == 5 {
                reward = 1.0 - 0.9 * (f64::from(n.step_count) / f64::from(self.config.max_steps));
                terminated = true;
                n.stage = 6;
            } else if self.config.wrong_pickup == WrongPickup::Terminate {
                terminated = true;
            }
        }
        if n.stage != 6 {
            n.stage = self.next_stage(s.stage, &n);
        }
        Transition {
            state: n,
            reward,
            terminated,
            truncated,
        }
    }

    /// Text picture in the style of Minigrid's `pprint_grid`: two characters per cell, `WG`
    /// wall, `LY`/`DY`/`__` locked/closed/open door, `KY` key, `BP` box, `>>`/`VV`/`<<`/`^^`
    /// agent; a final line tells what the agent carries.
    pub fn render(&self, s: &State) -> String {
        let mut out = String::new();
        for y in 0..i32::from(self.height()) {
            for x in 0..i32::from(self.width()) {
                if (x, y) == (i32::from(s.agent.x), i32::from(s.agent.y)) {
                    let c = ['>', 'V', '<', '^'][usize::from(s.dir.index())];
                    out.push(c);
                    out.push(c);
                    continue;
                }
                let key = self.config.key_color.letter();
                let (a, b) = match self.cell(s, x, y) {
                    Cell::Empty => (' ', ' '),
                    Cell::Wall => ('W', 'G'),
                    Cell::Door(DoorState::Open) => ('_', '_'),
                    Cell::Door(DoorState::Locked) => ('L', key),
                    Cell::Door(DoorState::Closed) => ('D', key),
                    Cell::Key => ('K', key),
                    Cell::Box => ('B', self.config.box_color.letter()),
                };
                out.push(a);
                out.push(b);
            }
            out.push('\n');
        }
        out.push_str(match s.carrying() {
            Some(Item::Key) => "carrying: key",
            Some(Item::Box) => "carrying: box",
            None => "carrying: nothing",
        });
        out
    }
}

/// The cell one step ahead. The agent is never on the border, so this stays in the grid.
fn step_pos(p: Pos, d: Dir) -> Pos {
    let (dx, dy) = d.vec();
    // p is an interior cell (x, y >= 1), so the results are in 0..=width.
    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
    Pos::new((i32::from(p.x) + dx) as u8, (i32::from(p.y) + dy) as u8)
}

impl tp2p_fault::Classify for UnknownAction {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Input
    }
}

impl tp2p_fault::Classify for WarehouseError {
    fn fault(&self) -> tp2p_fault::Fault {
        tp2p_fault::Fault::Input
    }
}

#[cfg(test)]
mod tests;
