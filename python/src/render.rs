//! `render_mode="rgb_array"`: the full grid as an RGB image, in Minigrid's colours.
//!
//! Hand-written (a few filled shapes per tile) because Minigrid's own renderer is Python and
//! pulling an image crate in for rectangles and a triangle would be more code than this. It is a
//! picture for people, not an observation: the agent's view is [`Warehouse::observe`].

use tp2p_warehouse::{Color, Dir, DoorState, Place, Pos, State, Warehouse};

/// Minigrid's `COLORS` for its colour indices.
fn rgb(c: Color) -> [u8; 3] {
    match c {
        Color::Red => [255, 0, 0],
        Color::Green => [0, 255, 0],
        Color::Blue => [0, 0, 255],
        Color::Purple => [112, 39, 195],
        Color::Yellow => [255, 255, 0],
        Color::Grey => [100, 100, 100],
    }
}

/// An RGB image buffer of `w × h` pixels in C order (`(y, x, channel)`).
struct Canvas {
    w: usize,
    px: Vec<u8>,
}

impl Canvas {
    /// Fills the pixels of tile `(tx, ty)` (size `t`) where `inside(u, v)` holds, with `u, v` in
    /// `[0, 1)` across and down the tile.
    fn shape(
        &mut self,
        tx: usize,
        ty: usize,
        t: usize,
        color: [u8; 3],
        inside: impl Fn(f64, f64) -> bool,
    ) {
        for dy in 0..t {
            for dx in 0..t {
                let (u, v) = ((dx as f64 + 0.5) / t as f64, (dy as f64 + 0.5) / t as f64);
                if inside(u, v) {
                    let k = ((ty * t + dy) * self.w + tx * t + dx) * 3;
                    if let Some(p) = self.px.get_mut(k..k + 3) {
                        p.copy_from_slice(&color);
                    }
                }
            }
        }
    }
}

/// The grid of `world` in state `s`, `tile` pixels per cell: an `(height·tile, width·tile, 3)`
/// image. Walls grey, the door in the key's colour (filled when locked, outlined when closed, a
/// thin frame when open), the key, the box (outlined), the agent a red triangle.
#[allow(clippy::many_single_char_names)] // x, y, w, h, c, p: the usual names on a grid
pub fn rgb_array(world: &Warehouse, s: &State, tile: usize) -> Vec<u8> {
    let (w, h) = (usize::from(world.width()), usize::from(world.height()));
    let mut c = Canvas {
        w: w * tile,
        px: vec![0; w * h * tile * tile * 3],
    };
    let key = rgb(world.config().key_color);
    let boxc = rgb(world.config().box_color);
    let grid = rgb(Color::Grey);
    for y in 0..h {
        for x in 0..w {
            // Grid lines, as Minigrid draws them.
            c.shape(x, y, tile, grid, |u, v| u < 0.031 || v < 0.031);
            let p = Pos::new(u8::try_from(x).unwrap_or(0), u8::try_from(y).unwrap_or(0));
            let border = x == 0 || y == 0 || x == w - 1 || y == h - 1;
            if p == world.door_pos() {
                match s.door {
                    DoorState::Locked => c.shape(x, y, tile, key, |_, _| true),
                    DoorState::Closed => c.shape(x, y, tile, key, |u, v| {
                        !(0.1..0.9).contains(&u) || !(0.1..0.9).contains(&v)
                    }),
                    DoorState::Open => c.shape(x, y, tile, key, |u, _| u > 0.88),
                }
            } else if border || p.x == world.split() {
                c.shape(x, y, tile, grid, |_, _| true);
            } else if s.key == Place::Floor(p) {
                c.shape(x, y, tile, key, |u, v| {
                    let head = (u - 0.5).powi(2) + (v - 0.3).powi(2) < 0.03;
                    let shaft = (0.45..0.55).contains(&u) && (0.3..0.85).contains(&v);
                    head || shaft || ((0.55..0.7).contains(&u) && (0.7..0.8).contains(&v))
                });
            } else if s.box_place == Place::Floor(p) {
                c.shape(x, y, tile, boxc, |u, v| {
                    let outer = (0.12..0.88).contains(&u) && (0.12..0.88).contains(&v);
                    let inner = (0.2..0.8).contains(&u) && (0.2..0.8).contains(&v);
                    outer && !inner
                });
            }
        }
    }
    let (ax, ay) = (usize::from(s.agent.x), usize::from(s.agent.y));
    let dir = s.dir;
    c.shape(ax, ay, tile, rgb(Color::Red), move |u, v| {
        // A triangle pointing right, rotated to the heading.
        let (a, b) = match dir {
            Dir::Right => (u, v),
            Dir::Down => (v, 1.0 - u),
            Dir::Left => (1.0 - u, 1.0 - v),
            Dir::Up => (1.0 - v, u),
        };
        a > 0.12 && a < 0.88 && (b - 0.5).abs() < 0.38 * (0.88 - a) / 0.76
    });
    c.px
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn picture_has_the_grid_size_and_the_colours_where_objects_are() {
        let world = Warehouse::fixed();
        let s = world.reset();
        let t = 8;
        let img = rgb_array(&world, &s, t);
        assert_eq!(img.len(), 6 * t * 11 * t * 3);
        let at = |x: usize, y: usize| {
            let k = (((y * t) + t / 2) * 11 * t + x * t + t / 2) * 3;
            [img[k], img[k + 1], img[k + 2]]
        };
        assert_eq!(at(0, 0), [100, 100, 100], "outer wall");
        assert_eq!(at(5, 2), [255, 255, 0], "the locked door is filled");
        assert_eq!(at(1, 1), [255, 0, 0], "the agent");
        assert_eq!(at(3, 1), [0, 0, 0], "an empty floor cell");
    }
}
