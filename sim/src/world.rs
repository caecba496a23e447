//! The maze of the paper's Fig. 2, in centimetres: a left corridor ending in a
//! dead end, a wider central area whose far side wall carries a poster on a
//! background, a right corridor, a room with a green floor reached by a branch
//! to the left and a room with a red floor straight ahead.
//!
//! Axes: x points east (right in the pictures), y north; headings are in
//! radians, 0 = east, counter-clockwise positive.

use serde::Serialize;
use std::fmt;
use std::ops::{Add, Mul, Sub};

/// A point or a vector in the plane (cm).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Vec2 {
    pub x: f64,
    pub y: f64,
}

impl Vec2 {
    pub const fn new(x: f64, y: f64) -> Self {
        Vec2 { x, y }
    }
    /// The unit vector at `angle` radians.
    pub fn from_angle(angle: f64) -> Self {
        Vec2::new(angle.cos(), angle.sin())
    }
    pub fn dot(self, o: Vec2) -> f64 {
        self.x * o.x + self.y * o.y
    }
    /// z component of the 3D cross product.
    pub fn cross(self, o: Vec2) -> f64 {
        self.x * o.y - self.y * o.x
    }
    pub fn norm(self) -> f64 {
        self.dot(self).sqrt()
    }
}

impl Add for Vec2 {
    type Output = Vec2;
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}

impl Sub for Vec2 {
    type Output = Vec2;
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}

impl Mul<f64> for Vec2 {
    type Output = Vec2;
    fn mul(self, k: f64) -> Vec2 {
        Vec2::new(self.x * k, self.y * k)
    }
}

/// Colours of walls and floors.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Colour {
    Grey,
    Red,
    Green,
}

impl Colour {
    /// Linear RGB in [0, 1] as seen by the camera under uniform lighting.
    pub fn rgb(self) -> [f64; 3] {
        match self {
            Colour::Grey => [0.6, 0.6, 0.6],
            Colour::Red => [0.85, 0.12, 0.1],
            Colour::Green => [0.12, 0.8, 0.1],
        }
    }
    pub fn name(self) -> &'static str {
        match self {
            Colour::Grey => "grey",
            Colour::Red => "red",
            Colour::Green => "green",
        }
    }
}

impl fmt::Display for Colour {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Which part of the maze a wall belongs to; the poster is told apart from
/// its background even when both have the same colour.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WallKind {
    Plain,
    Poster,
    Background,
}

/// A straight wall segment from `a` to `b`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wall {
    pub a: Vec2,
    pub b: Vec2,
    pub colour: Colour,
    pub kind: WallKind,
}

impl Wall {
    /// The point of the segment closest to `p`.
    pub fn closest_point(&self, p: Vec2) -> Vec2 {
        let ab = self.b - self.a;
        let t = ((p - self.a).dot(ab) / ab.dot(ab)).clamp(0.0, 1.0);
        self.a + ab * t
    }

    /// Distance along the ray `origin + t·dir` (|dir| = 1) to this wall, if it is hit.
    pub fn ray_distance(&self, origin: Vec2, dir: Vec2) -> Option<f64> {
        let ab = self.b - self.a;
        let denom = dir.cross(ab);
        if denom.abs() < 1e-12 {
            return None; // parallel
        }
        let ao = self.a - origin;
        let t = ao.cross(ab) / denom;
        let u = ao.cross(dir) / denom;
        (t >= 0.0 && (0.0..=1.0).contains(&u)).then_some(t)
    }
}

/// An axis-aligned rectangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    pub min: Vec2,
    pub max: Vec2,
}

impl Rect {
    pub const fn new(x0: f64, y0: f64, x1: f64, y1: f64) -> Self {
        Rect {
            min: Vec2::new(x0, y0),
            max: Vec2::new(x1, y1),
        }
    }
    pub fn contains(&self, p: Vec2) -> bool {
        (self.min.x..=self.max.x).contains(&p.x) && (self.min.y..=self.max.y).contains(&p.y)
    }
}

/// The colour of the poster and of the wall around it (independent settings).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
pub struct PosterConfig {
    pub poster: Colour,
    pub background: Colour,
}

impl PosterConfig {
    /// The four configurations of the paper: poster × background in {red, green}².
    pub const ALL: [PosterConfig; 4] = [
        PosterConfig {
            poster: Colour::Red,
            background: Colour::Red,
        },
        PosterConfig {
            poster: Colour::Red,
            background: Colour::Green,
        },
        PosterConfig {
            poster: Colour::Green,
            background: Colour::Red,
        },
        PosterConfig {
            poster: Colour::Green,
            background: Colour::Green,
        },
    ];
    /// Fig. 2's example: a green poster on a red background.
    pub const FIG2: PosterConfig = PosterConfig {
        poster: Colour::Green,
        background: Colour::Red,
    };

    /// True when poster and background differ (the paper's conflict situations).
    pub fn conflicting(&self) -> bool {
        self.poster != self.background
    }
}

impl fmt::Display for PosterConfig {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} poster on {}", self.poster, self.background)
    }
}

/// Half the width of every corridor (cm): 16 cm wide, so a centred robot
/// (7.4 cm) has both side walls 4.3 cm away, inside the proximeters' range
/// but in its weak upper part; they come clearly into view as it drifts.
pub const CORRIDOR_HALF_WIDTH: f64 = 8.0;
/// x of the left corridor's dead-end wall.
pub const DEAD_END_X: f64 = 0.0;
/// x where the left corridor opens into the wider area.
pub const AREA_WEST: f64 = 40.0;
/// x where the wider area narrows into the right corridor.
pub const AREA_EAST: f64 = 80.0;
/// y of the wider area's far (north) wall, the one with the poster.
pub const AREA_NORTH: f64 = 27.0;
/// x extent of the poster on the north wall.
pub const POSTER_X: (f64, f64) = (54.0, 66.0);
/// x of the centre line of the branch leading north to the green room.
pub const BRANCH_CENTRE: f64 = 113.0;
/// x extent of the branch leading north to the green room.
pub const BRANCH_X: (f64, f64) = (
    BRANCH_CENTRE - CORRIDOR_HALF_WIDTH,
    BRANCH_CENTRE + CORRIDOR_HALF_WIDTH,
);
/// y where the branch opens into the green room.
pub const GREEN_ROOM_SOUTH: f64 = 20.0;
/// The zone in front of the poster where the look must end (the dark grey zone of Fig. 2).
pub const LOOK_ZONE: Rect = Rect::new(
    POSTER_X.0,
    -CORRIDOR_HALF_WIDTH,
    POSTER_X.1,
    CORRIDOR_HALF_WIDTH,
);
/// The room with the green floor, to the left of the right corridor.
pub const GREEN_ROOM: Rect = Rect::new(98.0, GREEN_ROOM_SOUTH, 128.0, 44.0);
/// The room with the red floor, straight ahead at the end of the right corridor.
pub const RED_ROOM: Rect = Rect::new(BRANCH_X.1, -13.0, 146.0, 13.0);
/// Bounding box of the whole maze (for pictures).
pub const BOUNDS: Rect = Rect::new(DEAD_END_X, RED_ROOM.min.y, RED_ROOM.max.x, GREEN_ROOM.max.y);

/// The maze: its walls for one poster configuration.
#[derive(Clone, Debug)]
pub struct Maze {
    pub config: PosterConfig,
    walls: Vec<Wall>,
}

impl Maze {
    pub fn new(config: PosterConfig) -> Self {
        let h = CORRIDOR_HALF_WIDTH;
        let plain = |a: (f64, f64), b: (f64, f64)| Wall {
            a: Vec2::new(a.0, a.1),
            b: Vec2::new(b.0, b.1),
            colour: Colour::Grey,
            kind: WallKind::Plain,
        };
        let coloured = |a: (f64, f64), b: (f64, f64), colour, kind| Wall {
            a: Vec2::new(a.0, a.1),
            b: Vec2::new(b.0, b.1),
            colour,
            kind,
        };
        let (px0, px1) = POSTER_X;
        let (bx0, bx1) = BRANCH_X;
        let g = GREEN_ROOM;
        let r = RED_ROOM;
        let walls = vec![
            // south side, from the dead end to the red room
            plain((DEAD_END_X, -h), (r.min.x, -h)),
            plain((r.min.x, -h), (r.min.x, r.min.y)),
            plain((r.min.x, r.min.y), (r.max.x, r.min.y)),
            plain((r.max.x, r.min.y), (r.max.x, r.max.y)),
            plain((r.max.x, r.max.y), (r.min.x, r.max.y)),
            // the branch's east wall, also the red room's west wall above its entrance
            plain((bx1, h), (bx1, g.min.y)),
            // green room
            plain((bx1, g.min.y), (g.max.x, g.min.y)),
            plain((g.max.x, g.min.y), (g.max.x, g.max.y)),
            plain((g.max.x, g.max.y), (g.min.x, g.max.y)),
            plain((g.min.x, g.max.y), (g.min.x, g.min.y)),
            plain((g.min.x, g.min.y), (bx0, g.min.y)),
            plain((bx0, g.min.y), (bx0, h)),
            // right corridor, north side
            plain((bx0, h), (AREA_EAST, h)),
            // wider area with the poster on its north wall
            plain((AREA_EAST, h), (AREA_EAST, AREA_NORTH)),
            coloured(
                (AREA_EAST, AREA_NORTH),
                (px1, AREA_NORTH),
                config.background,
                WallKind::Background,
            ),
            coloured(
                (px1, AREA_NORTH),
                (px0, AREA_NORTH),
                config.poster,
                WallKind::Poster,
            ),
            coloured(
                (px0, AREA_NORTH),
                (AREA_WEST, AREA_NORTH),
                config.background,
                WallKind::Background,
            ),
            plain((AREA_WEST, AREA_NORTH), (AREA_WEST, h)),
            // left corridor, north side, and the dead end
            plain((AREA_WEST, h), (DEAD_END_X, h)),
            plain((DEAD_END_X, h), (DEAD_END_X, -h)),
        ];
        Maze { config, walls }
    }

    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// Adds a wall, as something new across a corridor (the lost study's injections).
    pub fn add_wall(&mut self, wall: Wall) {
        self.walls.push(wall);
    }

    /// The first wall hit by the ray from `origin` towards `angle`, with its distance.
    pub fn cast(&self, origin: Vec2, angle: f64) -> Option<(f64, &Wall)> {
        let dir = Vec2::from_angle(angle);
        self.walls
            .iter()
            .filter_map(|w| w.ray_distance(origin, dir).map(|d| (d, w)))
            .min_by(|a, b| a.0.total_cmp(&b.0))
    }

    /// Distance from `p` to the nearest wall.
    pub fn clearance(&self, p: Vec2) -> f64 {
        self.walls
            .iter()
            .map(|w| (w.closest_point(p) - p).norm())
            .fold(f64::INFINITY, f64::min)
    }

    /// The floor colour of the room containing `p`, if any.
    pub fn room_at(p: Vec2) -> Option<Colour> {
        if GREEN_ROOM.contains(p) {
            Some(Colour::Green)
        } else if RED_ROOM.contains(p) {
            Some(Colour::Red)
        } else {
            None
        }
    }
}

/// The parts of the maze, from the start to the rooms, for saying where something
/// happened (e.g. a replay's first contact with a wall).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Place {
    LeftCorridor,
    WiderArea,
    RightCorridor,
    /// The right corridor where the branch opens, up to the red room.
    Junction,
    /// The branch north to the green room, and the room.
    BranchOrGreenRoom,
    RedRoom,
}

impl Place {
    pub const ALL: [Place; 6] = [
        Place::LeftCorridor,
        Place::WiderArea,
        Place::RightCorridor,
        Place::Junction,
        Place::BranchOrGreenRoom,
        Place::RedRoom,
    ];

    /// The part of the maze that holds `p` (a robot's centre).
    pub fn of(p: Vec2) -> Place {
        if p.x < AREA_WEST {
            Place::LeftCorridor
        } else if p.x < AREA_EAST {
            Place::WiderArea
        } else if p.y >= GREEN_ROOM_SOUTH {
            Place::BranchOrGreenRoom
        } else if p.x >= BRANCH_X.1 {
            Place::RedRoom
        } else if p.y > CORRIDOR_HALF_WIDTH {
            Place::BranchOrGreenRoom
        } else if p.x < BRANCH_X.0 {
            Place::RightCorridor
        } else {
            Place::Junction
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Place::LeftCorridor => "left_corridor",
            Place::WiderArea => "wider_area",
            Place::RightCorridor => "right_corridor",
            Place::Junction => "junction",
            Place::BranchOrGreenRoom => "branch_or_green_room",
            Place::RedRoom => "red_room",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn places_follow_the_way_through_the_maze() {
        let at = |x, y| Place::of(Vec2::new(x, y));
        assert_eq!(at(10.0, 0.0), Place::LeftCorridor);
        assert_eq!(at(60.0, 20.0), Place::WiderArea);
        assert_eq!(at(90.0, -4.0), Place::RightCorridor);
        assert_eq!(at(BRANCH_CENTRE, 4.0), Place::Junction);
        assert_eq!(at(BRANCH_CENTRE, 15.0), Place::BranchOrGreenRoom);
        assert_eq!(at(GREEN_ROOM.max.x - 1.0, 40.0), Place::BranchOrGreenRoom);
        assert_eq!(at(140.0, -10.0), Place::RedRoom);
        assert_eq!(
            at(140.0, 10.0),
            Place::RedRoom,
            "the red room is wider than the corridor"
        );
        assert_eq!(
            at(125.0, 25.0),
            Place::BranchOrGreenRoom,
            "the green room is wider than the branch"
        );
    }
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn rays_hit_the_nearest_wall() {
        let maze = Maze::new(PosterConfig::FIG2);
        // from the middle of the left corridor, looking west at the dead end
        let (d, w) = maze
            .cast(Vec2::new(10.0, 0.0), std::f64::consts::PI)
            .unwrap();
        assert!((d - 10.0).abs() < 1e-9, "distance {d}");
        assert_eq!(w.kind, WallKind::Plain);
        // looking north in the corridor: the side wall
        let (d, _) = maze.cast(Vec2::new(10.0, 0.0), FRAC_PI_2).unwrap();
        assert!((d - CORRIDOR_HALF_WIDTH).abs() < 1e-9);
        // from the look zone, north: the poster, 27 cm away
        let (d, w) = maze.cast(Vec2::new(60.0, 0.0), FRAC_PI_2).unwrap();
        assert!((d - AREA_NORTH).abs() < 1e-9);
        assert_eq!((w.kind, w.colour), (WallKind::Poster, Colour::Green));
        // north-west from the same place: the red background
        let (_, w) = maze.cast(Vec2::new(60.0, 0.0), FRAC_PI_2 + 0.6).unwrap();
        assert_eq!((w.kind, w.colour), (WallKind::Background, Colour::Red));
    }

    #[test]
    fn maze_is_closed() {
        // every ray from inside the corridors hits a wall within the bounding box
        let maze = Maze::new(PosterConfig::FIG2);
        for origin in [
            Vec2::new(5.0, 0.0),
            Vec2::new(60.0, 10.0),
            Vec2::new(113.0, 30.0),
            Vec2::new(135.0, 0.0),
        ] {
            for k in 0..360 {
                let (d, _) = maze
                    .cast(origin, (k as f64).to_radians())
                    .expect("ray escaped");
                assert!(d < 200.0);
            }
        }
    }

    #[test]
    fn clearance_and_rooms() {
        let maze = Maze::new(PosterConfig::FIG2);
        assert!((maze.clearance(Vec2::new(20.0, 0.0)) - CORRIDOR_HALF_WIDTH).abs() < 1e-9);
        assert!((maze.clearance(Vec2::new(3.0, 0.0)) - 3.0).abs() < 1e-9);
        assert_eq!(Maze::room_at(Vec2::new(113.0, 30.0)), Some(Colour::Green));
        assert_eq!(Maze::room_at(Vec2::new(135.0, 0.0)), Some(Colour::Red));
        assert_eq!(Maze::room_at(Vec2::new(100.0, 0.0)), None);
        assert!(LOOK_ZONE.contains(Vec2::new(60.0, 0.0)));
        assert!(!LOOK_ZONE.contains(Vec2::new(50.0, 0.0)));
    }
}
