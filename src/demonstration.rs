//! Demonstrations: the recorded runs that are the model (SPEC §3, §9).

use crate::channel::{Channel, ChannelKind};
use crate::error::{Error, Result};

/// One recorded run: a sensor row and a motor row per sample, raw units.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Demonstration {
    /// Optional name (from the file, or given in code).
    pub name: Option<String>,
    /// `samples × sensor_count` values, one row per sample, in sensor-channel order.
    pub sensors: Vec<Vec<f64>>,
    /// `samples × motor_count` values, one row per sample, in motor-channel order.
    pub motors: Vec<Vec<f64>>,
}

impl Demonstration {
    /// A demonstration from its sensor and motor rows.
    pub fn new(sensors: Vec<Vec<f64>>, motors: Vec<Vec<f64>>) -> Self {
        Demonstration {
            name: None,
            sensors,
            motors,
        }
    }

    /// A demonstration from row-major arrays (`samples × sensor_count`, `samples × motor_count`).
    pub fn from_row_major(
        sensors: &[f64],
        motors: &[f64],
        samples: usize,
        sensor_count: usize,
        motor_count: usize,
    ) -> Result<Self> {
        if samples.checked_mul(sensor_count) != Some(sensors.len())
            || samples.checked_mul(motor_count) != Some(motors.len())
        {
            return Err(Error::size(format!(
                "demonstration of {samples} samples needs {} sensor and {} motor values, got {} and {}",
                samples.saturating_mul(sensor_count),
                samples.saturating_mul(motor_count),
                sensors.len(),
                motors.len()
            )));
        }
        let rows = |data: &[f64], width: usize| -> Vec<Vec<f64>> {
            if width == 0 {
                vec![Vec::new(); samples]
            } else {
                data.chunks(width).map(<[f64]>::to_vec).collect()
            }
        };
        Ok(Demonstration::new(
            rows(sensors, sensor_count),
            rows(motors, motor_count),
        ))
    }

    /// The same demonstration named `name`.
    pub fn with_name(mut self, name: &str) -> Self {
        self.name = Some(name.to_string());
        self
    }

    /// Number of samples L.
    pub fn samples(&self) -> usize {
        self.sensors.len()
    }

    /// [`Demonstration::validate`] against a model's channels, all of them in file order
    /// (the sensors and the motors picked out).
    pub fn validate_for(&self, channels: &[Channel]) -> Result<()> {
        let of_kind = |kind| {
            channels
                .iter()
                .filter(|c| c.kind == kind)
                .collect::<Vec<_>>()
        };
        self.validate(&of_kind(ChannelKind::Sensor), &of_kind(ChannelKind::Motor))
    }

    /// Checks SPEC §3/§9 against the model's channels: L ≥ 2, rows of the right width,
    /// finite values. Errors name the sample and the channel.
    pub fn validate(&self, sensors: &[&Channel], motors: &[&Channel]) -> Result<()> {
        let samples = self.sensors.len();
        if self.motors.len() != samples {
            return Err(Error::size(format!(
                "{} sensor rows but {} motor rows",
                samples,
                self.motors.len()
            )));
        }
        validate_rows(
            self.sensors.iter().map(Vec::as_slice),
            self.motors.iter().map(Vec::as_slice),
            samples,
            sensors,
            motors,
        )
    }
}

/// The checks of [`Demonstration::validate`] on `samples` sensor and motor rows: L ≥ 2,
/// rows of the channels' widths, finite values; errors name the sample and the channel.
pub(crate) fn validate_rows<'a>(
    sensor_rows: impl Iterator<Item = &'a [f64]>,
    motor_rows: impl Iterator<Item = &'a [f64]>,
    samples: usize,
    sensors: &[&Channel],
    motors: &[&Channel],
) -> Result<()> {
    if samples < 2 {
        return Err(Error::invalid(format!(
            "a demonstration needs at least 2 samples, this one has {samples}"
        )));
    }
    check_rows("sensor", sensor_rows, sensors)?;
    check_rows("motor", motor_rows, motors)
}

/// Rows of the width of `channels` (of kind `what`), every value finite.
fn check_rows<'a>(
    what: &str,
    rows: impl Iterator<Item = &'a [f64]>,
    channels: &[&Channel],
) -> Result<()> {
    for (t, row) in rows.enumerate() {
        if row.len() != channels.len() {
            return Err(Error::size(format!(
                "sample {t}: {} {what} values, expected {}",
                row.len(),
                channels.len()
            )));
        }
        for (value, channel) in row.iter().zip(channels.iter()) {
            if !value.is_finite() {
                return Err(Error::invalid(format!(
                    "sample {t}, channel '{}': {value} is not a finite number",
                    channel.name
                )));
            }
        }
    }
    Ok(())
}

/// The error of memory that cannot be had for `count` values of `what`.
pub(crate) fn cannot_allocate(count: usize, bytes_each: usize, what: &str) -> Error {
    Error::invalid(format!(
        "cannot allocate {count} values of {bytes_each} bytes for {what} (the memory cannot \
         be had)"
    ))
}

/// Room for `more` values in `vec`, or the error naming `what` could not be allocated.
pub(crate) fn reserve<T>(vec: &mut Vec<T>, more: usize, what: &str) -> Result<()> {
    vec.try_reserve(more)
        .map_err(|_| cannot_allocate(more, std::mem::size_of::<T>(), what))
}

/// A copy of `values`, made with a fallible allocation.
fn copy<T: Clone>(values: &[T], what: &str) -> Result<Vec<T>> {
    let mut out = Vec::new();
    reserve(&mut out, values.len(), what)?;
    out.extend_from_slice(values);
    Ok(out)
}

/// Where one demonstration's data sits in a [`DemoStore`].
#[derive(Clone, Debug)]
pub(crate) struct DemoInfo {
    pub name: Option<String>,
    /// L_i.
    pub samples: usize,
    /// Index of its first sample among all samples.
    pub first_sample: usize,
}

/// All demonstrations of a model, laid out for the tracker: sensor values per
/// demonstration sensor-major (`[k][t]`, contiguous in time), motor values sample-major
/// (`[t][m]`). Values are raw and clamped to their channel's range (SPEC §2).
#[derive(Clone, Debug, Default)]
pub(crate) struct DemoStore {
    pub sensor_count: usize,
    pub motor_count: usize,
    pub demos: Vec<DemoInfo>,
    pub sensors: Vec<f64>,
    pub motors: Vec<f64>,
    pub total_samples: usize,
    /// Smallest and largest recorded value of each motor channel (after clamping).
    pub motor_min: Vec<f64>,
    pub motor_max: Vec<f64>,
}

impl DemoStore {
    pub fn new(sensor_count: usize, motor_count: usize) -> Self {
        DemoStore {
            sensor_count,
            motor_count,
            motor_min: vec![f64::INFINITY; motor_count],
            motor_max: vec![f64::NEG_INFINITY; motor_count],
            ..Default::default()
        }
    }

    /// Appends a validated demonstration of `samples` sensor and motor rows, clamping
    /// every value. The memory is reserved first: when it cannot be had, the error names
    /// it and the store is unchanged.
    pub fn push_rows<'a>(
        &mut self,
        name: Option<String>,
        sensor_rows: impl Iterator<Item = &'a [f64]> + Clone,
        motor_rows: impl Iterator<Item = &'a [f64]>,
        samples: usize,
        sensors: &[&Channel],
        motors: &[&Channel],
    ) -> Result<()> {
        let values = |width: usize| samples.saturating_mul(width);
        reserve(
            &mut self.sensors,
            values(sensors.len()),
            "the recorded sensor values",
        )?;
        reserve(
            &mut self.motors,
            values(motors.len()),
            "the recorded motor values",
        )?;
        reserve(&mut self.demos, 1, "the demonstrations' list")?;
        for (k, channel) in sensors.iter().enumerate() {
            let rows = sensor_rows.clone().take(samples);
            self.sensors.extend(rows.map(|row| channel.clamp(row[k])));
        }
        for row in motor_rows.take(samples) {
            for (m, (&v, c)) in row.iter().zip(motors).enumerate() {
                let v = c.clamp(v);
                self.motors.push(v);
                self.motor_min[m] = self.motor_min[m].min(v);
                self.motor_max[m] = self.motor_max[m].max(v);
            }
        }
        self.demos.push(DemoInfo {
            name,
            samples,
            first_sample: self.total_samples,
        });
        self.total_samples += samples;
        Ok(())
    }

    /// A copy of the store, made with fallible allocations.
    pub fn try_clone(&self) -> Result<DemoStore> {
        Ok(DemoStore {
            sensor_count: self.sensor_count,
            motor_count: self.motor_count,
            demos: copy(&self.demos, "the demonstrations' list")?,
            sensors: copy(&self.sensors, "the recorded sensor values")?,
            motors: copy(&self.motors, "the recorded motor values")?,
            total_samples: self.total_samples,
            motor_min: self.motor_min.clone(),
            motor_max: self.motor_max.clone(),
        })
    }

    /// Recorded values of sensor `k` in demonstration `i`, one per sample.
    pub fn sensor(&self, i: usize, k: usize) -> &[f64] {
        let d = &self.demos[i];
        let start = d.first_sample * self.sensor_count + k * d.samples;
        &self.sensors[start..start + d.samples]
    }

    /// Motor rows of demonstration `i`, `samples × motor_count`.
    pub fn motors(&self, i: usize) -> &[f64] {
        let d = &self.demos[i];
        let start = d.first_sample * self.motor_count;
        &self.motors[start..start + d.samples * self.motor_count]
    }

    /// Demonstration `i` back as rows (clamped values).
    pub fn demonstration(&self, i: usize) -> Demonstration {
        let d = &self.demos[i];
        let sensors = (0..d.samples)
            .map(|t| {
                (0..self.sensor_count)
                    .map(|k| self.sensor(i, k)[t])
                    .collect()
            })
            .collect();
        let motors = if self.motor_count == 0 {
            vec![Vec::new(); d.samples]
        } else {
            self.motors(i)
                .chunks(self.motor_count)
                .map(<[f64]>::to_vec)
                .collect()
        };
        Demonstration {
            name: d.name.clone(),
            sensors,
            motors,
        }
    }

    /// The same store without demonstration `left_out` (the others in order, their
    /// values copied as they are).
    pub fn without(&self, left_out: usize) -> DemoStore {
        let mut out = DemoStore::new(self.sensor_count, self.motor_count);
        for (i, d) in self.demos.iter().enumerate() {
            if i == left_out {
                continue;
            }
            let sensors = d.first_sample * self.sensor_count;
            out.sensors
                .extend_from_slice(&self.sensors[sensors..sensors + d.samples * self.sensor_count]);
            let motors = self.motors(i);
            for row in motors.chunks(self.motor_count.max(1)) {
                for (m, &v) in row.iter().enumerate() {
                    out.motor_min[m] = out.motor_min[m].min(v);
                    out.motor_max[m] = out.motor_max[m].max(v);
                }
            }
            out.motors.extend_from_slice(motors);
            out.demos.push(DemoInfo {
                name: d.name.clone(),
                samples: d.samples,
                first_sample: out.total_samples,
            });
            out.total_samples += d.samples;
        }
        out
    }

    /// Bytes held by the recorded values.
    pub fn bytes(&self) -> usize {
        (self.sensors.len() + self.motors.len()) * std::mem::size_of::<f64>()
    }
}
