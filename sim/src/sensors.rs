//! The robot's sensors: six front- and side-facing infrared proximeters and one
//! pixel at the centre of the front camera.
//!
//! The proximeters follow the e-puck model of the Enki simulator the paper
//! used. Each sensor sits where Enki puts it on the body (slightly inside the
//! 3.7 cm radius) and casts three rays, at −15°, 0° and +15° from its axis.
//! A ray meeting a wall at distance x returns the response
//! m·(c − x0²) / ((x − x0)² + c − x0²), flat at m closer than x0 and 0 beyond
//! the 12 cm range; the sensor's value is the sum of the two side rays plus the
//! centre ray minus twice the response at the centre distance / cos 15°, so a
//! wall facing the sensor gives exactly the response at its distance. Gaussian
//! noise (sd 10) is added to the value, which is kept in [0, m] and turned
//! back into a distance by inverting the response. As the paper says
//! (§4.1, §4.6.1), the distance reading saturates outside 1–5 cm.

use crate::robot::Pose;
use crate::world::{Maze, Vec2, WallKind};
use rand::Rng;
use rand_distr::{Distribution, Normal};
use std::f64::consts::PI;

/// Closest distance the proximeters resolve (cm); nearer walls read the same.
pub const PROX_MIN: f64 = 1.0;
/// Farthest distance the proximeters resolve (cm); farther walls, or none, read this.
pub const PROX_MAX: f64 = 5.0;
/// Range of a proximeter ray (cm); beyond it nothing reflects at all (Enki: 12 cm).
pub const PROX_RAY_RANGE: f64 = 12.0;
/// Largest sensor value, reached closer than `IR_X0` (Enki's m).
pub const IR_MAX_VALUE: f64 = 3731.0;
/// Distance (cm) below which a ray's response is flat at the maximum (Enki's x0).
const IR_X0: f64 = 0.3;
/// Shape constant of the response (Enki's c, cm²).
const IR_C: f64 = 0.7;
/// Half aperture of a proximeter's beam: its side rays are this far off its axis.
const APERTURE: f64 = 15.0 * PI / 180.0;
/// Directions of the rays of a proximeter's beam, relative to its axis.
const BEAM_RAYS: [f64; 3] = [-APERTURE, 0.0, APERTURE];

/// One infrared proximeter: where it sits on the body (cm, x forward, y left
/// of the centre) and where it looks, relative to the heading.
#[derive(Clone, Copy, Debug)]
pub struct Proximeter {
    pub name: &'static str,
    pub position: (f64, f64),
    pub angle: f64,
}

/// The six front- and side-facing proximeters of the e-puck, placed as in
/// Enki's model (the two rear ones, at ±142°, are not used).
pub const PROXIMETERS: [Proximeter; 6] = [
    Proximeter {
        name: "prox_front_right",
        position: (3.35, -1.05),
        angle: -18.0 * PI / 180.0,
    },
    Proximeter {
        name: "prox_diag_right",
        position: (2.3, -2.6),
        angle: -45.0 * PI / 180.0,
    },
    Proximeter {
        name: "prox_right",
        position: (0.0, -3.3),
        angle: -90.0 * PI / 180.0,
    },
    Proximeter {
        name: "prox_left",
        position: (0.0, 3.3),
        angle: 90.0 * PI / 180.0,
    },
    Proximeter {
        name: "prox_diag_left",
        position: (2.3, 2.6),
        angle: 45.0 * PI / 180.0,
    },
    Proximeter {
        name: "prox_front_left",
        position: (3.35, 1.05),
        angle: 18.0 * PI / 180.0,
    },
];

/// Name of the camera channel.
pub const CAMERA: &str = "camera";
/// Number of sensor values per reading: six proximeters and the camera pixel.
pub const SENSOR_COUNT: usize = PROXIMETERS.len() + 1;

/// Response of one ray meeting a wall `distance` cm away.
pub fn ray_response(distance: f64) -> f64 {
    if distance < IR_X0 {
        IR_MAX_VALUE
    } else if distance > PROX_RAY_RANGE {
        0.0
    } else {
        let d = distance - IR_X0;
        IR_MAX_VALUE * (IR_C - IR_X0 * IR_X0) / (d * d + IR_C - IR_X0 * IR_X0)
    }
}

/// The sensor value from the distances along its three rays (∞: no wall in range).
pub fn beam_value(rays: [f64; 3]) -> f64 {
    ray_response(rays[0]) + ray_response(rays[2]) + ray_response(rays[1])
        - 2.0 * ray_response(rays[1] / APERTURE.cos())
}

/// Sensor value of a wall facing the sensor `distance` cm away: the response itself.
pub fn facing_value(distance: f64) -> f64 {
    let side = distance / APERTURE.cos();
    beam_value([side, distance, side])
}

/// The inverse of the response: a sensor value in [0, m] back to a distance
/// (cm), then saturated to [PROX_MIN, PROX_MAX].
pub fn value_to_distance(value: f64) -> f64 {
    let v = value.clamp(0.0, IR_MAX_VALUE);
    let d = if v <= 0.0 {
        PROX_RAY_RANGE
    } else if v >= IR_MAX_VALUE {
        IR_X0 / 2.0
    } else {
        IR_X0 + ((IR_X0 * IR_X0 - IR_C) * (1.0 - IR_MAX_VALUE / v)).sqrt()
    };
    d.clamp(PROX_MIN, PROX_MAX)
}

/// The camera's one-value summary of a pixel colour: 1 for pure red, 0 for
/// pure green, ½ for any grey.
pub fn redness(rgb: [f64; 3]) -> f64 {
    ((rgb[0] - rgb[1] + 1.0) / 2.0).clamp(0.0, 1.0)
}

/// Noise levels of the sensors.
#[derive(Clone, Copy, Debug)]
pub struct SensorNoise {
    /// Standard deviation of the Gaussian noise on a proximeter's value (Enki: 10).
    pub value_sd: f64,
    /// Standard deviation of the noise on each camera colour component.
    pub camera_sd: f64,
}

impl Default for SensorNoise {
    fn default() -> Self {
        SensorNoise {
            value_sd: 10.0,
            camera_sd: 0.03,
        }
    }
}

impl SensorNoise {
    pub const NONE: SensorNoise = SensorNoise {
        value_sd: 0.0,
        camera_sd: 0.0,
    };
}

/// What the camera pixel sees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CameraView {
    /// The value reported on the camera channel, in [0, 1].
    pub redness: f64,
    /// Which kind of wall the pixel is on.
    pub kind: WallKind,
}

/// Where proximeter `p` sits in the world and the direction it looks in.
pub fn proximeter_ray(pose: &Pose, p: &Proximeter) -> (Vec2, f64) {
    let (c, s) = (pose.heading.cos(), pose.heading.sin());
    let (px, py) = p.position;
    (
        pose.position + Vec2::new(c * px - s * py, s * px + c * py),
        pose.heading + p.angle,
    )
}

/// Noise-free distance along each ray of proximeter `p`'s beam (∞ where no wall is within range).
pub fn ray_distances(maze: &Maze, pose: &Pose, p: &Proximeter) -> [f64; 3] {
    let (origin, axis) = proximeter_ray(pose, p);
    BEAM_RAYS.map(|a| match maze.cast(origin, axis + a) {
        Some((d, _)) if d <= PROX_RAY_RANGE => d,
        _ => f64::INFINITY,
    })
}

/// Noise-free value of proximeter `p`.
pub fn sensor_value(maze: &Maze, pose: &Pose, p: &Proximeter) -> f64 {
    beam_value(ray_distances(maze, pose, p))
}

/// Noise-free reading of proximeter `p` (cm).
pub fn wall_distance(maze: &Maze, pose: &Pose, p: &Proximeter) -> f64 {
    value_to_distance(sensor_value(maze, pose, p))
}

/// Where the camera sits: at the front of the body, looking ahead (Enki's e-puck: 3.7 cm).
pub const CAMERA_FORWARD: f64 = 3.7;

/// The ray of the camera's centre pixel: its origin and direction.
fn camera_ray(pose: &Pose) -> (Vec2, f64) {
    (
        pose.position + Vec2::from_angle(pose.heading) * CAMERA_FORWARD,
        pose.heading,
    )
}

/// The camera pixel, noise-free: the wall straight ahead of the camera.
pub fn camera_view(maze: &Maze, pose: &Pose) -> CameraView {
    let (origin, angle) = camera_ray(pose);
    match maze.cast(origin, angle) {
        Some((_, wall)) => CameraView {
            redness: redness(wall.colour.rgb()),
            kind: wall.kind,
        },
        None => CameraView {
            redness: 0.5,
            kind: WallKind::Plain,
        },
    }
}

/// One noisy reading of every sensor, in the channel order of [`channel_names`].
pub fn read(maze: &Maze, pose: &Pose, noise: &SensorNoise, rng: &mut impl Rng) -> Vec<f64> {
    let value_noise = Normal::new(0.0, noise.value_sd).expect("finite sd");
    let mut values: Vec<f64> = PROXIMETERS
        .iter()
        .map(|p| value_to_distance(sensor_value(maze, pose, p) + value_noise.sample(rng)))
        .collect();
    let (origin, angle) = camera_ray(pose);
    let rgb = match maze.cast(origin, angle) {
        Some((_, wall)) => wall.colour.rgb(),
        None => [0.5; 3],
    };
    let colour_noise = Normal::new(0.0, noise.camera_sd).expect("finite sd");
    let noisy = rgb.map(|c| (c + colour_noise.sample(rng)).clamp(0.0, 1.0));
    values.push(redness(noisy));
    values
}

/// Sensor channel names, proximeters first, then the camera.
pub fn channel_names() -> Vec<&'static str> {
    PROXIMETERS
        .iter()
        .map(|p| p.name)
        .chain(std::iter::once(CAMERA))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::RADIUS;
    use crate::world::{PosterConfig, CORRIDOR_HALF_WIDTH};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn response_matches_enki_curve() {
        // m at contact, m (c − x0²) / c at x = 0, 0 beyond the range
        assert_eq!(ray_response(0.1), IR_MAX_VALUE);
        assert!((ray_response(IR_X0) - IR_MAX_VALUE).abs() < 1e-9);
        assert!((ray_response(1.0) - 3731.0 * 0.61 / 1.1).abs() < 1e-9);
        assert!((ray_response(5.0) - 3731.0 * 0.61 / (4.7 * 4.7 + 0.61)).abs() < 1e-9);
        assert_eq!(ray_response(12.5), 0.0);
        // a facing wall reads exactly the one-ray response
        for d in [0.5, 1.0, 2.5, 4.0, 7.0] {
            assert!((facing_value(d) - ray_response(d)).abs() < 1e-9, "d = {d}");
        }
    }

    #[test]
    fn inverse_response_recovers_distances_inside_the_range() {
        for d in [1.0, 1.5, 2.0, 3.3, 4.0, 4.99] {
            assert!(
                (value_to_distance(facing_value(d)) - d).abs() < 1e-9,
                "d = {d}"
            );
        }
    }

    #[test]
    fn readings_saturate_outside_one_to_five_cm() {
        assert_eq!(value_to_distance(facing_value(0.0)), PROX_MIN);
        assert_eq!(value_to_distance(facing_value(0.5)), PROX_MIN);
        assert_eq!(value_to_distance(facing_value(5.5)), PROX_MAX);
        assert_eq!(value_to_distance(facing_value(11.0)), PROX_MAX);
        assert_eq!(value_to_distance(0.0), PROX_MAX);
        assert_eq!(value_to_distance(-20.0), PROX_MAX);
        assert_eq!(value_to_distance(2.0 * IR_MAX_VALUE), PROX_MIN);
        // strictly non-linear: the value drop per cm shrinks with the distance
        let slope = |d: f64| facing_value(d) - facing_value(d + 1.0);
        assert!(slope(1.0) > 5.0 * slope(3.0));
    }

    #[test]
    fn proximeters_sit_where_enki_puts_them() {
        let pose = Pose::new(10.0, 5.0, FRAC_PI_2);
        // the left side sensor, 3.3 cm left of the centre, looks west when the robot faces north
        let (origin, angle) = proximeter_ray(&pose, &PROXIMETERS[3]);
        assert!((origin - Vec2::new(6.7, 5.0)).norm() < 1e-12);
        assert!((angle - PI).abs() < 1e-12);
        for p in PROXIMETERS {
            let r = (p.position.0 * p.position.0 + p.position.1 * p.position.1).sqrt();
            assert!(r <= RADIUS && r > 3.0, "{}: {r}", p.name);
        }
    }

    /// Expected reading of a straight wall `h` cm from the sensor, its normal
    /// `tilt` radians from the beam axis.
    fn oblique_wall(h: f64, tilt: f64) -> f64 {
        let ray = |a: f64| h / (tilt + a).cos();
        value_to_distance(beam_value([ray(-APERTURE), ray(0.0), ray(APERTURE)]))
    }

    #[test]
    fn proximeters_measure_the_corridor() {
        let maze = Maze::new(PosterConfig::FIG2);
        let exact = |pose: Pose| {
            read(
                &maze,
                &pose,
                &SensorNoise::NONE,
                &mut ChaCha8Rng::seed_from_u64(0),
            )
        };
        let centred = exact(Pose::new(20.0, 0.0, 0.0));
        assert_eq!(centred.len(), SENSOR_COUNT);
        // side proximeters, 3.3 cm from the centre, see the walls at the rest of the half width
        let side = CORRIDOR_HALF_WIDTH - 3.3;
        assert!((centred[2] - side).abs() < 1e-9 && (centred[3] - side).abs() < 1e-9);
        // along the 45° rays the walls are beyond 5 cm, and nothing is ahead
        assert_eq!(
            [centred[0], centred[1], centred[4], centred[5]],
            [PROX_MAX; 4]
        );
        assert!((centred[6] - 0.5).abs() < 1e-9, "grey wall ahead");
        // 2 cm to the right of the centre line
        let off = exact(Pose::new(20.0, -2.0, 0.0));
        assert!((off[2] - (side - 2.0)).abs() < 1e-9);
        assert_eq!(off[3], PROX_MAX); // 6.7 cm: saturated
        let diag = oblique_wall(CORRIDOR_HALF_WIDTH - 2.0 - 2.6, 45f64.to_radians());
        assert!((off[1] - diag).abs() < 1e-9, "{} vs {diag}", off[1]);
        // the oblique wall reads farther than the wall's distance along its normal
        assert!(diag > CORRIDOR_HALF_WIDTH - 2.0 - 2.6);
        // out of the corridor into the wider area the left wall disappears
        let area = exact(Pose::new(50.0, 0.0, 0.0));
        assert_eq!(area[3], PROX_MAX);
        assert!((area[2] - side).abs() < 1e-9);
    }

    #[test]
    fn front_proximeters_see_the_dead_end() {
        let maze = Maze::new(PosterConfig::FIG2);
        for gap in [0.5, 1.5, 3.0, 4.0, 8.0] {
            let pose = Pose::new(RADIUS + gap, 0.0, PI);
            let r = read(
                &maze,
                &pose,
                &SensorNoise::NONE,
                &mut ChaCha8Rng::seed_from_u64(0),
            );
            // the beam, 18° off the wall's normal, from the sensor 3.35 cm ahead of the centre
            let (origin, _) = proximeter_ray(&pose, &PROXIMETERS[0]);
            let expected = oblique_wall(origin.x, 18f64.to_radians());
            assert!(
                (r[0] - expected).abs() < 1e-9 && (r[5] - expected).abs() < 1e-9,
                "gap {gap}: {r:?}"
            );
        }
    }

    #[test]
    fn noise_grows_with_distance_and_stays_in_range() {
        let maze = Maze::new(PosterConfig::FIG2);
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        let spread = |gap: f64, rng: &mut ChaCha8Rng| {
            let pose = Pose::new(RADIUS + gap, 0.0, PI);
            let v: Vec<f64> = (0..400)
                .map(|_| read(&maze, &pose, &SensorNoise::default(), rng)[0])
                .collect();
            assert!(v.iter().all(|x| (PROX_MIN..=PROX_MAX).contains(x)));
            let mean = v.iter().sum::<f64>() / v.len() as f64;
            (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
        };
        let near = spread(1.5, &mut rng);
        let far = spread(3.8, &mut rng);
        assert!(near > 0.0 && far > 3.0 * near, "near {near}, far {far}");
        // below the model's σ of 0.5 cm
        assert!(far < 0.3, "far {far}");
    }

    #[test]
    fn camera_tells_poster_from_background() {
        let maze = Maze::new(PosterConfig::FIG2);
        let at_poster = camera_view(&maze, &Pose::new(60.0, 0.0, FRAC_PI_2));
        assert_eq!(at_poster.kind, WallKind::Poster);
        assert!(at_poster.redness < 0.2); // green
        let aside = camera_view(&maze, &Pose::new(60.0, 0.0, FRAC_PI_2 + 0.4));
        assert_eq!(aside.kind, WallKind::Background);
        assert!(aside.redness > 0.8); // red
        let corridor = camera_view(&maze, &Pose::new(20.0, 0.0, 0.0));
        assert!((corridor.redness - 0.5).abs() < 1e-9);
    }
}
