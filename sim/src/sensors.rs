//! The robot's sensors: six front- and side-facing infrared proximeters and one
//! pixel at the centre of the front camera.
//!
//! A proximeter's raw output is the reflected infrared intensity, which falls
//! off non-linearly with the distance to the wall; the receiver saturates
//! closer than 1 cm and the reflection is lost in the noise floor beyond 5 cm.
//! Its beam is a cone: three rays at −15°, 0° and +15° whose intensities are
//! averaged (the scheme of the Enki simulator the paper used), so a corner
//! comes into view gradually. The robot's driver linearises the intensity back
//! into a distance, calibrated on a wall facing the sensor, so each proximeter
//! reads a distance in cm that saturates at 1 cm and at 5 cm, with noise that
//! grows with the distance (the intensity noise is uniform).

use crate::robot::{Pose, RADIUS};
use crate::world::{Maze, WallKind};
use rand::Rng;
use rand_distr::{Distribution, Normal};
use std::f64::consts::PI;

/// Closest distance the proximeters resolve (cm); nearer walls read the same.
pub const PROX_MIN: f64 = 1.0;
/// Farthest distance the proximeters resolve (cm); farther walls, or none, read this.
pub const PROX_MAX: f64 = 5.0;
/// Range of a proximeter ray (cm); beyond it nothing reflects at all.
pub const PROX_RAY_RANGE: f64 = 12.0;
/// Distance (cm) at which the reflected intensity is half of its value at contact.
const HALF_INTENSITY_DISTANCE: f64 = 2.0;
/// Directions of the rays of a proximeter's beam, relative to its axis.
const BEAM_RAYS: [f64; 3] = [-15.0 * PI / 180.0, 0.0, 15.0 * PI / 180.0];

/// One infrared proximeter: where it looks, relative to the heading.
#[derive(Clone, Copy, Debug)]
pub struct Proximeter {
    pub name: &'static str,
    pub angle: f64,
}

/// The six front- and side-facing proximeters of the e-puck (the two rear ones are not used).
pub const PROXIMETERS: [Proximeter; 6] = [
    Proximeter {
        name: "prox_front_right",
        angle: -18.0 * PI / 180.0,
    },
    Proximeter {
        name: "prox_diag_right",
        angle: -45.0 * PI / 180.0,
    },
    Proximeter {
        name: "prox_right",
        angle: -90.0 * PI / 180.0,
    },
    Proximeter {
        name: "prox_left",
        angle: 90.0 * PI / 180.0,
    },
    Proximeter {
        name: "prox_diag_left",
        angle: 45.0 * PI / 180.0,
    },
    Proximeter {
        name: "prox_front_left",
        angle: 18.0 * PI / 180.0,
    },
];

/// Name of the camera channel.
pub const CAMERA: &str = "camera";
/// Number of sensor values per reading: six proximeters and the camera pixel.
pub const SENSOR_COUNT: usize = PROXIMETERS.len() + 1;

/// Reflected intensity (1 = contact) along one ray meeting a wall `distance` cm away.
pub fn ray_intensity(distance: f64) -> f64 {
    if distance > PROX_RAY_RANGE {
        return 0.0;
    }
    let d = distance.max(PROX_MIN) / HALF_INTENSITY_DISTANCE;
    1.0 / (1.0 + d * d)
}

/// Beam intensity for a wall facing the sensor `distance` cm away: the mean over
/// the rays, the side ones meeting the wall farther, at distance / cos(angle).
pub fn intensity(distance: f64) -> f64 {
    BEAM_RAYS
        .iter()
        .map(|a| ray_intensity(distance / a.cos()))
        .sum::<f64>()
        / BEAM_RAYS.len() as f64
}

/// The driver's linearisation: beam intensity back to the distance of a facing
/// wall, in [PROX_MIN, PROX_MAX] (the response is monotonic, so bisection).
pub fn linearise(intensity_value: f64) -> f64 {
    if intensity_value >= intensity(PROX_MIN) {
        return PROX_MIN;
    }
    if intensity_value <= intensity(PROX_MAX) {
        return PROX_MAX;
    }
    let (mut near, mut far) = (PROX_MIN, PROX_MAX);
    for _ in 0..50 {
        let mid = 0.5 * (near + far);
        if intensity(mid) > intensity_value {
            near = mid;
        } else {
            far = mid;
        }
    }
    0.5 * (near + far)
}

/// The camera's one-value summary of a pixel colour: 1 for pure red, 0 for
/// pure green, ½ for any grey.
pub fn redness(rgb: [f64; 3]) -> f64 {
    ((rgb[0] - rgb[1] + 1.0) / 2.0).clamp(0.0, 1.0)
}

/// Noise levels of the sensors.
#[derive(Clone, Copy, Debug)]
pub struct SensorNoise {
    /// Standard deviation of the additive noise on the proximeter intensity.
    pub intensity_sd: f64,
    /// Relative amplitude of the per-reading gain variation of a proximeter (uniform ±).
    pub gain: f64,
    /// Standard deviation of the noise on each camera colour component.
    pub camera_sd: f64,
}

impl Default for SensorNoise {
    fn default() -> Self {
        SensorNoise {
            intensity_sd: 0.004,
            gain: 0.03,
            camera_sd: 0.03,
        }
    }
}

impl SensorNoise {
    pub const NONE: SensorNoise = SensorNoise {
        intensity_sd: 0.0,
        gain: 0.0,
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

/// Where proximeter `p` sits on the body and the direction it looks in.
pub fn proximeter_ray(pose: &Pose, p: &Proximeter) -> (crate::world::Vec2, f64) {
    let angle = pose.heading + p.angle;
    (
        pose.position + crate::world::Vec2::from_angle(angle) * RADIUS,
        angle,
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

/// Noise-free beam intensity of proximeter `p`.
pub fn beam_intensity(maze: &Maze, pose: &Pose, p: &Proximeter) -> f64 {
    ray_distances(maze, pose, p)
        .iter()
        .map(|&d| ray_intensity(d))
        .sum::<f64>()
        / BEAM_RAYS.len() as f64
}

/// Noise-free reading of proximeter `p` (cm).
pub fn wall_distance(maze: &Maze, pose: &Pose, p: &Proximeter) -> f64 {
    linearise(beam_intensity(maze, pose, p))
}

/// The camera pixel, noise-free: the wall straight ahead of the body's centre.
pub fn camera_view(maze: &Maze, pose: &Pose) -> CameraView {
    match maze.cast(pose.position, pose.heading) {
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
    let intensity_noise = Normal::new(0.0, noise.intensity_sd).expect("finite sd");
    let mut values: Vec<f64> = PROXIMETERS
        .iter()
        .map(|p| {
            let gain = 1.0 + rng.random_range(-noise.gain..=noise.gain);
            linearise(beam_intensity(maze, pose, p) * gain + intensity_noise.sample(rng))
        })
        .collect();
    let rgb = match maze.cast(pose.position, pose.heading) {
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
    use crate::world::{PosterConfig, CORRIDOR_HALF_WIDTH};
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn linearisation_inverts_the_response_inside_the_range() {
        for d in [1.0, 1.5, 2.0, 3.3, 4.0, 4.99] {
            assert!((linearise(intensity(d)) - d).abs() < 1e-9, "d = {d}");
        }
    }

    #[test]
    fn response_saturates_outside_one_to_five_cm() {
        assert_eq!(intensity(0.2), intensity(0.5));
        assert!(intensity(0.2) > intensity(1.0));
        assert_eq!(linearise(intensity(0.0)), PROX_MIN);
        assert_eq!(linearise(intensity(0.5)), PROX_MIN);
        assert_eq!(linearise(intensity(5.5)), PROX_MAX);
        assert_eq!(linearise(intensity(11.0)), PROX_MAX);
        assert_eq!(linearise(intensity(f64::INFINITY)), PROX_MAX);
        // strictly non-linear: the intensity drop per cm shrinks with the distance
        let slope = |d: f64| intensity(d) - intensity(d + 1.0);
        assert!(slope(1.0) > 2.0 * slope(3.0));
    }

    /// Expected reading of a straight wall `h` cm from the sensor, its normal
    /// `tilt` radians from the beam axis.
    fn oblique_wall(h: f64, tilt: f64) -> f64 {
        linearise(
            BEAM_RAYS
                .iter()
                .map(|a| ray_intensity(h / (tilt + a).cos()))
                .sum::<f64>()
                / 3.0,
        )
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
        // side proximeters see the walls at the body's clearance
        let gap = CORRIDOR_HALF_WIDTH - RADIUS;
        assert!((centred[2] - gap).abs() < 1e-9 && (centred[3] - gap).abs() < 1e-9);
        // along the 45° rays the walls are beyond 5 cm, and nothing is ahead
        assert_eq!(
            [centred[0], centred[1], centred[4], centred[5]],
            [PROX_MAX; 4]
        );
        assert!((centred[6] - 0.5).abs() < 1e-9, "grey wall ahead");
        // 2 cm to the right of the centre line
        let off = exact(Pose::new(20.0, -2.0, 0.0));
        assert!((off[2] - (gap - 2.0)).abs() < 1e-9);
        assert_eq!(off[3], PROX_MAX); // 5.3 cm: saturated
        let s45 = 45f64.to_radians().sin();
        let diag = oblique_wall(CORRIDOR_HALF_WIDTH - 2.0 - RADIUS * s45, 45f64.to_radians());
        assert!((off[1] - diag).abs() < 1e-9, "{} vs {diag}", off[1]);
        // the oblique wall reads farther than along the beam's axis alone would say
        assert!(diag > oblique_wall(CORRIDOR_HALF_WIDTH - 2.0 - RADIUS * s45, 0.0));
        // out of the corridor into the wider area the left wall disappears
        let area = exact(Pose::new(50.0, 0.0, 0.0));
        assert_eq!(area[3], PROX_MAX);
        assert!((area[2] - gap).abs() < 1e-9);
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
            // the beam, 18° off the wall's normal, from the body's edge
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
        assert!(near > 0.0 && far > 1.5 * near, "near {near}, far {far}");
        // well below the model's σ of 0.5 cm
        assert!(far < 0.3);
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
