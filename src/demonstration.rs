//! Demonstrations: the recorded runs that are the model (SPEC §3, §9).

use crate::channel::{Channel, ChannelKind};
use crate::error::{Error, Result};
use crate::limits::Limits;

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
                    crate::error::excerpt(&channel.name)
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

/// Rows of one kind (sensor or motor) of a demonstration as the loaders read them:
/// the values one row after the other, without an allocation per row. A row whose
/// width differs from the first row's is remembered (the demonstration is refused when
/// it is checked), its values appended all the same.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Table {
    /// Rows read.
    pub rows: usize,
    /// Width of the first row.
    pub width: usize,
    /// The values, row-major.
    pub values: Vec<f64>,
    /// The first row (index, width) whose width is not the first row's.
    pub odd: Option<(usize, usize)>,
}

impl Table {
    /// Ends a row of `width` values, already appended to `values`.
    pub fn end_row(&mut self, width: usize) {
        if self.rows == 0 {
            self.width = width;
        } else if width != self.width && self.odd.is_none() {
            self.odd = Some((self.rows, width));
        }
        self.rows += 1;
    }

    /// Checks SPEC §9 row widths against `expected` values a row: the first row that
    /// differs is named.
    fn check(&self, what: &str, expected: usize) -> Result<()> {
        let odd = match self.odd {
            _ if self.rows > 0 && self.width != expected => Some((0, self.width)),
            odd => odd,
        };
        match odd {
            Some((t, width)) => Err(Error::size(format!(
                "sample {t}: {width} {what} values, expected {expected}"
            ))),
            None => Ok(()),
        }
    }
}

/// One demonstration as the loaders read it (inline rows or a CSV file), before it is
/// checked against the channels and stored.
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct FlatDemo {
    pub name: Option<String>,
    pub sensors: Table,
    pub motors: Table,
}

impl FlatDemo {
    /// Number of samples L (sensor rows).
    pub fn samples(&self) -> usize {
        self.sensors.rows
    }

    /// Checks SPEC §3/§9 against `sensor_count` sensor and `motor_count` motor channels:
    /// as many sensor rows as motor rows, L ≥ 2, rows of the right width. The values
    /// are finite: the loaders refuse others as they read them.
    pub fn check(&self, sensor_count: usize, motor_count: usize) -> Result<()> {
        let samples = self.sensors.rows;
        if self.motors.rows != samples {
            return Err(Error::size(format!(
                "{samples} sensor rows but {} motor rows",
                self.motors.rows
            )));
        }
        if samples < 2 {
            return Err(Error::invalid(format!(
                "a demonstration needs at least 2 samples, this one has {samples}"
            )));
        }
        self.sensors.check("sensor", sensor_count)?;
        self.motors.check("motor", motor_count)
    }

    /// The demonstration as rows (for [`crate::io::demo_set::DemoSet`]); `check` passed.
    pub fn into_demonstration(self) -> Demonstration {
        let rows = |table: Table| -> Vec<Vec<f64>> {
            if table.width == 0 {
                vec![Vec::new(); table.rows]
            } else {
                table
                    .values
                    .chunks(table.width)
                    .map(<[f64]>::to_vec)
                    .collect()
            }
        };
        Demonstration {
            name: self.name,
            sensors: rows(self.sensors),
            motors: rows(self.motors),
        }
    }
}

/// A channel's range `(min, max)`, which its values are clamped to (SPEC §2).
pub(crate) type Range = (f64, f64);

/// One demonstration in a [`DemoStore`]: its values, each kind in one block of exactly
/// its size.
#[derive(Clone, Debug)]
pub(crate) struct DemoInfo {
    pub name: Option<String>,
    /// L_i.
    pub samples: usize,
    /// Index of its first sample among all samples.
    pub first_sample: usize,
    /// Sensor values, sensor-major (`[k][t]`, contiguous in time).
    sensors: Vec<f64>,
    /// Motor values, sample-major (`[t][m]`).
    motors: Vec<f64>,
}

/// All demonstrations of a model, laid out for the tracker: sensor values per
/// demonstration sensor-major (`[k][t]`, contiguous in time), motor values sample-major
/// (`[t][m]`), one block per demonstration allocated at its size (a store grows by a
/// demonstration's worth, never by doubling). Values are raw and clamped to their
/// channel's range (SPEC §2).
#[derive(Clone, Debug, Default)]
pub(crate) struct DemoStore {
    pub sensor_count: usize,
    pub motor_count: usize,
    pub demos: Vec<DemoInfo>,
    pub total_samples: usize,
    /// Smallest and largest recorded value of each motor channel (after clamping).
    pub motor_min: Vec<f64>,
    pub motor_max: Vec<f64>,
    /// [`Limits::demo_bytes`] of every demonstration, summed.
    pub held_bytes: u64,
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

    /// Appends a validated demonstration, clamping every value to its channel's range
    /// `(min, max)` (sensors', motors'). Fails, changing nothing, when the memory for it
    /// cannot be had (the error names it).
    pub fn push(
        &mut self,
        demo: &Demonstration,
        sensors: &[Range],
        motors: &[Range],
    ) -> Result<()> {
        self.append(
            demo.name.clone(),
            demo.samples(),
            (sensors, motors),
            |t, k| demo.sensors[t][k],
            |t, m| demo.motors[t][m],
        )
    }

    /// [`DemoStore::push`] of a demonstration as the loaders read it (`check` passed),
    /// given its sensors' and motors' ranges `(min, max)`.
    pub fn push_flat(&mut self, demo: FlatDemo, sensors: &[Range], motors: &[Range]) -> Result<()> {
        let samples = demo.samples();
        let FlatDemo {
            name,
            sensors: s,
            motors: m,
        } = demo;
        self.push_row_major(name, &s.values, &m.values, samples, (sensors, motors))
    }

    /// [`DemoStore::push`] of a validated demonstration given as row-major arrays,
    /// `samples × sensors` and `samples × motors` values, clamped to `ranges` (sensors',
    /// motors').
    pub fn push_row_major(
        &mut self,
        name: Option<String>,
        sensor_values: &[f64],
        motor_values: &[f64],
        samples: usize,
        ranges: (&[Range], &[Range]),
    ) -> Result<()> {
        let (ns, nm) = (ranges.0.len(), ranges.1.len());
        self.append(
            name,
            samples,
            ranges,
            |t, k| sensor_values[t * ns + k],
            |t, j| motor_values[t * nm + j],
        )
    }

    /// Keeps the first `count` demonstrations only.
    pub fn truncate(&mut self, count: usize) {
        if count >= self.demos.len() {
            return;
        }
        let values = self.sensor_count + self.motor_count;
        for d in &self.demos[count..] {
            let name_bytes = d.name.as_ref().map_or(0, String::len);
            self.held_bytes -= Limits::demo_bytes(d.samples, values, name_bytes);
        }
        self.total_samples = self.demos[count].first_sample;
        self.demos.truncate(count);
        self.motor_min = vec![f64::INFINITY; self.motor_count];
        self.motor_max = vec![f64::NEG_INFINITY; self.motor_count];
        for d in &self.demos {
            for row in d.motors.chunks(self.motor_count.max(1)) {
                for (m, &v) in row.iter().enumerate() {
                    self.motor_min[m] = self.motor_min[m].min(v);
                    self.motor_max[m] = self.motor_max[m].max(v);
                }
            }
        }
    }

    /// Appends `samples` samples whose sensor value (t, k) is `sensor(t, k)` and motor
    /// value (t, m) is `motor(t, m)`, clamped to `ranges` (sensors', motors'; SPEC §2).
    fn append(
        &mut self,
        name: Option<String>,
        samples: usize,
        ranges: (&[Range], &[Range]),
        sensor: impl Fn(usize, usize) -> f64,
        motor: impl Fn(usize, usize) -> f64,
    ) -> Result<()> {
        let (sensors, motors) = ranges;
        let block = |width: usize, what: &str| -> Result<Vec<f64>> {
            let count = samples.saturating_mul(width);
            let mut values = Vec::new();
            values
                .try_reserve_exact(count)
                .map_err(|_| cannot_allocate(count, std::mem::size_of::<f64>(), what))?;
            Ok(values)
        };
        let (mut sensor_values, mut motor_values) = (
            block(sensors.len(), "the recorded sensor values")?,
            block(motors.len(), "the recorded motor values")?,
        );
        reserve(&mut self.demos, 1, "the demonstrations' list")?;
        for (k, &(min, max)) in sensors.iter().enumerate() {
            sensor_values.extend((0..samples).map(|t| sensor(t, k).clamp(min, max)));
        }
        for t in 0..samples {
            for (m, &(min, max)) in motors.iter().enumerate() {
                let v = motor(t, m).clamp(min, max);
                motor_values.push(v);
                self.motor_min[m] = self.motor_min[m].min(v);
                self.motor_max[m] = self.motor_max[m].max(v);
            }
        }
        let values = self.sensor_count + self.motor_count;
        let name_bytes = name.as_ref().map_or(0, String::len);
        self.held_bytes = self
            .held_bytes
            .saturating_add(Limits::demo_bytes(samples, values, name_bytes));
        self.demos.push(DemoInfo {
            name,
            samples,
            first_sample: self.total_samples,
            sensors: sensor_values,
            motors: motor_values,
        });
        self.total_samples += samples;
        Ok(())
    }

    /// A copy of the store, made with fallible allocations.
    pub fn try_clone(&self) -> Result<DemoStore> {
        let mut demos = Vec::new();
        reserve(&mut demos, self.demos.len(), "the demonstrations' list")?;
        for d in &self.demos {
            demos.push(DemoInfo {
                name: d.name.clone(),
                samples: d.samples,
                first_sample: d.first_sample,
                sensors: copy(&d.sensors, "the recorded sensor values")?,
                motors: copy(&d.motors, "the recorded motor values")?,
            });
        }
        Ok(DemoStore {
            demos,
            motor_min: self.motor_min.clone(),
            motor_max: self.motor_max.clone(),
            ..*self
        })
    }

    /// Recorded values of sensor `k` in demonstration `i`, one per sample.
    #[inline]
    pub fn sensor(&self, i: usize, k: usize) -> &[f64] {
        let d = &self.demos[i];
        &d.sensors[k * d.samples..(k + 1) * d.samples]
    }

    /// Motor rows of demonstration `i`, `samples × motor_count`.
    #[inline]
    pub fn motors(&self, i: usize) -> &[f64] {
        &self.demos[i].motors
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
        let values = self.sensor_count + self.motor_count;
        for (i, d) in self.demos.iter().enumerate() {
            if i == left_out {
                continue;
            }
            for row in d.motors.chunks(self.motor_count.max(1)) {
                for (m, &v) in row.iter().enumerate() {
                    out.motor_min[m] = out.motor_min[m].min(v);
                    out.motor_max[m] = out.motor_max[m].max(v);
                }
            }
            let name_bytes = d.name.as_ref().map_or(0, String::len);
            out.held_bytes += Limits::demo_bytes(d.samples, values, name_bytes);
            out.demos.push(DemoInfo {
                first_sample: out.total_samples,
                ..d.clone()
            });
            out.total_samples += d.samples;
        }
        out
    }

    /// Bytes held by the recorded values.
    pub fn bytes(&self) -> usize {
        self.total_samples * (self.sensor_count + self.motor_count) * std::mem::size_of::<f64>()
    }
}
