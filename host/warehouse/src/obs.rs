//! Minigrid's partial observation (`MiniGridEnv.gen_obs`), byte for byte.
//!
//! The agent sees a `VIEW × VIEW` square ahead of it, rotated so that it stands at the bottom
//! middle `(VIEW/2, VIEW-1)` looking up. Minigrid builds it with `Grid.slice` (outside the grid
//! is wall), `rotate_left` `dir+1` times, then `Grid.process_vis` (walls and closed doors hide
//! what is behind them, row by row from the agent outward), then puts the carried object (or
//! nothing) in the agent's cell, and encodes each visible cell as `(OBJECT_TO_IDX,
//! COLOR_TO_IDX, state)`; hidden cells are `(0, 0, 0)` ("unseen").
//!
//! Here view cell `(i, j)` is read directly from world cell
//! `agent + (VIEW-1-j)·forward + (i-VIEW/2)·right` (Minigrid's `get_view_coords` inverted),
//! which is what the slice-and-rotate produces.

use serde::ser::{Serialize, SerializeStruct, Serializer};

use super::{Cell, Dir, DoorState, Item, State, Warehouse};

/// Side of the agent's square view (Minigrid's default `agent_view_size`).
pub const VIEW: usize = 7;

#[allow(clippy::cast_possible_truncation, clippy::cast_possible_wrap)]
const VIEW_I32: i32 = VIEW as i32;
const UNSEEN: [u8; 3] = [0, 0, 0];
const EMPTY: [u8; 3] = [1, 0, 0];
const WALL: [u8; 3] = [2, 5, 0];
const OBJ_DOOR: u8 = 4;
const OBJ_KEY: u8 = 5;
const OBJ_BOX: u8 = 7;

/// Minigrid's observation: `image` is the `(VIEW, VIEW, 3)` uint8 array in `NumPy`'s C order
/// (index `(i·VIEW + j)·3 + channel`, `i` across and `j` down the agent's view), plus the heading.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Observation {
    /// The 147 bytes of `obs["image"]`.
    pub image: [u8; VIEW * VIEW * 3],
    /// `obs["direction"]`.
    pub direction: Dir,
}

impl Observation {
    /// `(object, colour, state)` of view cell `(i, j)`; `None` outside the view.
    pub fn cell(&self, i: usize, j: usize) -> Option<[u8; 3]> {
        if i >= VIEW || j >= VIEW {
            return None;
        }
        let k = (i * VIEW + j) * 3;
        Some([self.image[k], self.image[k + 1], self.image[k + 2]])
    }
}

impl Serialize for Observation {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut st = serializer.serialize_struct("Observation", 2)?;
        st.serialize_field("image", &self.image[..])?;
        st.serialize_field("direction", &self.direction.index())?;
        st.end()
    }
}

impl Warehouse {
    /// The observation Minigrid returns for state `s` (its `gen_obs` with
    /// `see_through_walls=False`).
    pub fn observe(&self, s: &State) -> Observation {
        let (fx, fy) = s.dir.vec();
        let (rx, ry) = s.dir.right().vec();
        let (ax, ay) = (i32::from(s.agent.x), i32::from(s.agent.y));
        let (half, last) = (VIEW_I32 / 2, VIEW_I32 - 1);
        let mut cells = [[Cell::Empty; VIEW]; VIEW];
        for (i, col) in (0i32..).zip(cells.iter_mut()) {
            for (j, cell) in (0i32..).zip(col.iter_mut()) {
                let ahead = last - j;
                let side = i - half;
                *cell = self.cell(s, ax + ahead * fx + side * rx, ay + ahead * fy + side * ry);
            }
        }
        let vis = process_vis(&cells);
        let mut image = [0u8; VIEW * VIEW * 3];
        for i in 0..VIEW {
            for j in 0..VIEW {
                let code = if !vis[i][j] {
                    UNSEEN
                } else if (i, j) == (VIEW / 2, VIEW - 1) {
                    match s.carrying() {
                        Some(Item::Key) => [OBJ_KEY, self.config.key_color.index(), 0],
                        Some(Item::Box) => [OBJ_BOX, self.config.box_color.index(), 0],
                        None => EMPTY,
                    }
                } else {
                    self.encode(cells[i][j])
                };
                let k = (i * VIEW + j) * 3;
                image[k..k + 3].copy_from_slice(&code);
            }
        }
        Observation {
            image,
            direction: s.dir,
        }
    }

    fn encode(&self, c: Cell) -> [u8; 3] {
        let key = self.config.key_color.index();
        match c {
            Cell::Empty => EMPTY,
            Cell::Wall => WALL,
            Cell::Door(d) => {
                let state = match d {
                    DoorState::Open => 0,
                    DoorState::Closed => 1,
                    DoorState::Locked => 2,
                };
                [OBJ_DOOR, key, state]
            }
            Cell::Key => [OBJ_KEY, key, 0],
            Cell::Box => [OBJ_BOX, self.config.box_color.index(), 0],
        }
    }
}

/// `WorldObj.see_behind` is false only for walls and doors that are not open.
fn opaque(c: Cell) -> bool {
    matches!(
        c,
        Cell::Wall | Cell::Door(DoorState::Closed | DoorState::Locked)
    )
}

/// `Grid.process_vis` with the agent at `(VIEW/2, VIEW-1)`, loop for loop: rows from the
/// agent's outward; in each, a left-to-right then a right-to-left sweep spreads visibility
/// sideways and one row up from every visible see-through cell.
fn process_vis(cells: &[[Cell; VIEW]; VIEW]) -> [[bool; VIEW]; VIEW] {
    let mut mask = [[false; VIEW]; VIEW];
    mask[VIEW / 2][VIEW - 1] = true;
    for j in (0..VIEW).rev() {
        for i in 0..VIEW - 1 {
            if !mask[i][j] || opaque(cells[i][j]) {
                continue;
            }
            mask[i + 1][j] = true;
            if j > 0 {
                mask[i + 1][j - 1] = true;
                mask[i][j - 1] = true;
            }
        }
        for i in (1..VIEW).rev() {
            if !mask[i][j] || opaque(cells[i][j]) {
                continue;
            }
            mask[i - 1][j] = true;
            if j > 0 {
                mask[i - 1][j - 1] = true;
                mask[i][j - 1] = true;
            }
        }
    }
    mask
}
