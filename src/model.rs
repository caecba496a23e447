//! The model: channels, parameters and demonstrations (SPEC §2, §3, §8).

use crate::channel::{channel_problems, Channel, ChannelKind};
use crate::demonstration::{DemoStore, Demonstration, Range};
use crate::error::{Error, Result};
use crate::io::demo_set::{self, DemoSet, ModelParts, Source};
use crate::limits::Limits;
use crate::params::Params;
use std::path::Path;
use std::sync::Arc;

/// Demonstrations with their channels and parameters. There is no training: the
/// demonstrations are the model.
///
/// ```
/// use btr::{Channel, Demonstration, Model, Params};
/// let mut model = Model::new(
///     vec![Channel::sensor("distance", 0.0, 1.0, 0.1), Channel::motor("speed", -1.0, 1.0)],
///     Params::default(),
/// )?;
/// model.add_demo(Demonstration::new(
///     vec![vec![0.9], vec![0.5], vec![0.1]],
///     vec![vec![1.0], vec![0.5], vec![0.0]],
/// ))?;
/// assert_eq!(model.demo_count(), 1);
/// let mut replay = model.replay()?;
/// let step = replay.step(&[0.9])?;
/// assert_eq!(step.command.len(), 1);
/// # Ok::<(), btr::Error>(())
/// ```
#[derive(Clone, Debug)]
pub struct Model {
    channels: Vec<Channel>,
    params: Params,
    sensor_channels: Vec<usize>,
    motor_channels: Vec<usize>,
    store: Arc<DemoStore>,
    limits: Limits,
}

impl Model {
    /// A model without demonstrations, under the default [`Limits`]. Checks the channels
    /// (SPEC §2: unique names, at least one sensor and one motor, valid ranges; at most
    /// `max_channels`) and the parameters (SPEC §8).
    pub fn new(channels: Vec<Channel>, params: Params) -> Result<Self> {
        Model::with_limits(channels, params, Limits::default())
    }

    /// [`Model::new`] under `limits`: at most `max_channels` channels, and its
    /// demonstrations ([`Model::add_demo`]) and replays within the other caps.
    pub fn with_limits(channels: Vec<Channel>, params: Params, limits: Limits) -> Result<Self> {
        if channels.len() > limits.max_channels {
            return Err(Error::invalid(format!(
                "{} channels, {}",
                channels.len(),
                Limits::exceeded("channels", limits.max_channels, "max_channels")
            )));
        }
        if let Some(problem) = channel_problems(&channels).into_iter().next() {
            return Err(problem);
        }
        let of_kind = |kind| {
            channels
                .iter()
                .enumerate()
                .filter(|(_, c)| c.kind == kind)
                .map(|(i, _)| i)
                .collect::<Vec<_>>()
        };
        let sensor_channels = of_kind(ChannelKind::Sensor);
        let motor_channels = of_kind(ChannelKind::Motor);
        params.check()?;
        let store = DemoStore::new(sensor_channels.len(), motor_channels.len());
        Ok(Model {
            channels,
            params,
            sensor_channels,
            motor_channels,
            store: Arc::new(store),
            limits,
        })
    }

    /// The model of a demo set read from a file (or made in code): its channels and
    /// parameters checked as by [`Model::new`], its demonstrations added in order as by
    /// [`Model::add_demo`], replays made under its limits.
    pub fn from_demo_set(demo_set: DemoSet) -> Result<Self> {
        let DemoSet {
            channels,
            params,
            demos,
            limits,
        } = demo_set;
        let mut model = Model::with_limits(channels, params, limits)?;
        for demo in demos {
            model.add_demo(demo)?;
        }
        Ok(model)
    }

    /// The model's channels, parameters, limits and demonstrations (values clamped to
    /// their channels' ranges).
    pub fn to_demo_set(&self) -> DemoSet {
        DemoSet {
            channels: self.channels.clone(),
            params: self.params.clone(),
            demos: (0..self.demo_count())
                .map(|i| self.store.demonstration(i))
                .collect(),
            limits: self.limits,
        }
    }

    /// Loads a demo-set file (SPEC §9); CSV demonstrations resolve relative to it.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        load_file(path.as_ref())
    }

    /// The model of a demo set loaded for it (its demonstrations already stored).
    pub(crate) fn from_parts(parts: ModelParts) -> Result<Self> {
        let mut model = Model::with_limits(parts.channels, parts.params, parts.limits)?;
        model.store = Arc::new(parts.store);
        Ok(model)
    }

    /// Parses a demo-set JSON document (SPEC §9); `{"file": …}` demonstrations resolve
    /// relative to the current directory.
    pub fn from_json(json: &str) -> Result<Self> {
        load_str(json, None, Path::new("."))
    }

    /// The former name of [`Model::from_json`].
    #[deprecated(
        since = "0.1.1",
        note = "renamed `from_json`, like the C `btr_model_from_json`"
    )]
    pub fn from_json_str(json: &str) -> Result<Self> {
        Self::from_json(json)
    }

    /// The former name of [`Model::add_demo`].
    #[deprecated(
        since = "0.1.1",
        note = "renamed `add_demo`, like the C `btr_model_add_demo`"
    )]
    pub fn add_demonstration(&mut self, demo: Demonstration) -> Result<()> {
        self.add_demo(demo)
    }

    /// Adds one demonstration, within the model's [`Limits`] (`max_demos`,
    /// `max_samples_per_demo`, `max_total_samples`, and `max_model_bytes` counted by
    /// [`Limits::demo_bytes`] and [`Model::held_bytes`]). Replays made before keep the
    /// demonstrations they had. On error (also when its memory cannot be had) the model
    /// is unchanged.
    pub fn add_demo(&mut self, demo: Demonstration) -> Result<()> {
        let index = self.store.demos.len();
        self.check_new_demo(demo.samples())?;
        demo.validate_for(&self.channels)
            .map_err(|e| e.context(format!("demonstration {index}")))?;
        // its name too (check_new_demo counted its values and record)
        let name_bytes = demo.name.as_ref().map_or(0, String::len);
        self.check_new_bytes(demo.samples(), name_bytes)?;
        let (sensor_ranges, motor_ranges) = self.ranges();
        writable(&mut self.store)?
            .push(&demo, &sensor_ranges, &motor_ranges)
            .map_err(|e| e.context(format!("demonstration {index}")))
    }

    /// Adds a demonstration given as row-major arrays, `samples × sensor_count` and
    /// `samples × motor_count` values, as [`Model::add_demo`] does (the same checks and
    /// messages), without making rows of it first.
    pub fn add_demo_row_major(
        &mut self,
        sensors: &[f64],
        motors: &[f64],
        samples: usize,
    ) -> Result<()> {
        let index = self.store.demos.len();
        self.check_new_demo(samples)?;
        let (ns, nm) = (self.sensor_count(), self.motor_count());
        if samples.checked_mul(ns) != Some(sensors.len())
            || samples.checked_mul(nm) != Some(motors.len())
        {
            return Err(Error::size(format!(
                "demonstration of {samples} samples needs {} sensor and {} motor values, got {} and {}",
                samples.saturating_mul(ns),
                samples.saturating_mul(nm),
                sensors.len(),
                motors.len()
            )));
        }
        let pick = |indices: &[usize]| -> Vec<&Channel> {
            indices.iter().map(|&i| &self.channels[i]).collect()
        };
        crate::demonstration::validate_rows(
            sensors.chunks(ns.max(1)).take(samples),
            motors.chunks(nm.max(1)).take(samples),
            samples,
            &pick(&self.sensor_channels),
            &pick(&self.motor_channels),
        )
        .map_err(|e| e.context(format!("demonstration {index}")))?;
        self.push_row_major(None, sensors, motors, index, samples)
    }

    /// Stores a checked demonstration of `samples` samples, row-major, as demonstration
    /// `index`, clamping its values to their channels' ranges.
    fn push_row_major(
        &mut self,
        name: Option<String>,
        sensors: &[f64],
        motors: &[f64],
        index: usize,
        samples: usize,
    ) -> Result<()> {
        let (sensor_ranges, motor_ranges) = self.ranges();
        writable(&mut self.store)?
            .push_row_major(
                name,
                sensors,
                motors,
                samples,
                (&sensor_ranges, &motor_ranges),
            )
            .map_err(|e| e.context(format!("demonstration {index}")))
    }

    /// The clamping ranges of the sensor and of the motor channels (SPEC §2).
    fn ranges(&self) -> (Vec<Range>, Vec<Range>) {
        let ranges = |indices: &[usize]| -> Vec<Range> {
            indices
                .iter()
                .map(|&i| (self.channels[i].min, self.channels[i].max))
                .collect()
        };
        (ranges(&self.sensor_channels), ranges(&self.motor_channels))
    }

    /// Refuses one more demonstration of `samples` samples named by `name_bytes` bytes
    /// that would make the model hold more than `max_model_bytes`.
    fn check_new_bytes(&self, samples: usize, name_bytes: usize) -> Result<()> {
        let index = self.store.demos.len();
        let values = self.sensor_channels.len() + self.motor_channels.len();
        let adding = Limits::demo_bytes(samples, values, name_bytes);
        self.limits
            .check_model_bytes(self.held_bytes(), adding)
            .map_err(|e| e.context(format!("demonstration {index}")))
    }

    /// Refuses one more demonstration of `samples` samples beyond `max_samples_per_demo`,
    /// `max_total_samples`, `max_demos` or `max_model_bytes` (its values and record,
    /// [`Limits::demo_bytes`], added to [`Model::held_bytes`]), naming the cap — the one a
    /// loader reading its rows one by one would meet first.
    pub fn check_new_demo(&self, samples: usize) -> Result<()> {
        let limits = &self.limits;
        let index = self.store.demos.len();
        let refuse =
            |message: String| Err(Error::invalid(format!("demonstration {index}: {message}")));
        // The count first, then the samples as they come, then the bytes: the order in
        // which a load meets the caps.
        if index >= limits.max_demos {
            return refuse(format!(
                "the model would have {}",
                Limits::exceeded("demonstrations", limits.max_demos, "max_demos")
            ));
        }
        let room = limits
            .max_total_samples
            .saturating_sub(self.store.total_samples);
        let per_demo = samples > limits.max_samples_per_demo;
        if per_demo && limits.max_samples_per_demo <= room {
            return refuse(format!(
                "{samples} samples, {}",
                Limits::exceeded(
                    "samples",
                    limits.max_samples_per_demo,
                    "max_samples_per_demo"
                )
            ));
        }
        if samples > room {
            return refuse(format!(
                "{samples} samples with the {} before, {}",
                self.store.total_samples,
                Limits::exceeded(
                    "samples in all",
                    limits.max_total_samples,
                    "max_total_samples"
                )
            ));
        }
        self.check_new_bytes(samples, 0)
    }

    /// Bytes the model holds ([`Limits::demo_bytes`] of every demonstration, and the
    /// channels' names): what [`Limits::max_model_bytes`] bounds.
    pub fn held_bytes(&self) -> u64 {
        let names: usize = self.channels.iter().map(|c| c.name.len()).sum();
        self.store.held_bytes.saturating_add(names as u64)
    }

    /// Replaces the parameters (checked first; on error nothing changes). Existing
    /// replays keep theirs.
    pub fn set_params(&mut self, params: Params) -> Result<()> {
        params.check()?;
        self.params = params;
        Ok(())
    }

    /// The caps this model's replays are made under: [`Limits::default`] for a model
    /// made with [`Model::new`], the loader's limits for a loaded one.
    pub fn limits(&self) -> &Limits {
        &self.limits
    }

    /// Replaces the caps that replays of this model are made under.
    pub fn set_limits(&mut self, limits: Limits) {
        self.limits = limits;
    }

    /// Every channel, in file order.
    pub fn channels(&self) -> &[Channel] {
        &self.channels
    }

    /// The sensor channels, in order.
    pub fn sensor_channels(&self) -> Vec<&Channel> {
        self.sensor_channels
            .iter()
            .map(|&i| &self.channels[i])
            .collect()
    }

    /// The motor channels, in order.
    pub fn motor_channels(&self) -> Vec<&Channel> {
        self.motor_channels
            .iter()
            .map(|&i| &self.channels[i])
            .collect()
    }

    /// Sensor channel names, in order.
    pub fn sensor_names(&self) -> Vec<&str> {
        self.sensor_channels()
            .into_iter()
            .map(|c| c.name.as_str())
            .collect()
    }

    /// Motor channel names, in order.
    pub fn motor_names(&self) -> Vec<&str> {
        self.motor_channels()
            .into_iter()
            .map(|c| c.name.as_str())
            .collect()
    }

    /// The parameters.
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// n_s.
    pub fn sensor_count(&self) -> usize {
        self.sensor_channels.len()
    }

    /// n_m.
    pub fn motor_count(&self) -> usize {
        self.motor_channels.len()
    }

    /// N.
    pub fn demo_count(&self) -> usize {
        self.store.demos.len()
    }

    /// L_i of every demonstration.
    pub fn demo_lengths(&self) -> Vec<usize> {
        self.store.demos.iter().map(|d| d.samples).collect()
    }

    /// L_demo, the number of samples of one demonstration, if it exists.
    pub fn demo_length(&self, demo: usize) -> Option<usize> {
        self.store.demos.get(demo).map(|d| d.samples)
    }

    /// The latent cells of a replay of the current demonstrations and parameters,
    /// Σ_i L_i · C_r (SPEC §3; saturating at `usize::MAX`).
    pub fn cell_count(&self) -> usize {
        self.store
            .total_samples
            .saturating_mul(self.params.oversampling)
    }

    /// The threads a replay made now steps on: the `threads` parameter, or for 0 every
    /// core the system offers (1 if it cannot tell).
    pub fn effective_threads(&self) -> usize {
        match self.params.threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            t => t,
        }
    }

    /// The name of every demonstration (`None` for one without), in the order of
    /// [`Replay::trajectory_probabilities`](crate::Replay::trajectory_probabilities). A CSV demonstration is named by its
    /// entry's `name`, else by its file's stem.
    pub fn demo_names(&self) -> Vec<Option<&str>> {
        self.store.demos.iter().map(|d| d.name.as_deref()).collect()
    }

    /// Demonstration `index` (values clamped to their channels' ranges), if it exists.
    pub fn demonstration(&self, index: usize) -> Option<Demonstration> {
        (index < self.demo_count()).then(|| self.store.demonstration(index))
    }

    /// The recorded values (clamped to the channel's range) of sensor `sensor` (an index
    /// among the sensor channels) in demonstration `demo`, one per sample; `None` out of
    /// range. Borrowed from the model, without a copy.
    pub fn recorded_sensor(&self, demo: usize, sensor: usize) -> Option<&[f64]> {
        (demo < self.demo_count() && sensor < self.sensor_count())
            .then(|| self.store.sensor(demo, sensor))
    }

    /// Bytes of recorded values held by the model.
    pub fn data_bytes(&self) -> usize {
        self.store.bytes()
    }

    /// The model as a demo-set JSON document with inline demonstrations.
    pub fn to_json_string(&self) -> String {
        self.to_demo_set().to_json().to_string()
    }

    pub(crate) fn store(&self) -> &Arc<DemoStore> {
        &self.store
    }

    /// The same model without demonstration `left_out` (the others keep their order),
    /// with `params` and the sensor channels' σ replaced by `sigmas` (one per sensor
    /// channel, in order; checked by the caller).
    pub(crate) fn leave_out(&self, left_out: usize, params: Params, sigmas: &[f64]) -> Model {
        let mut channels = self.channels.clone();
        for (&k, &sigma) in self.sensor_channels.iter().zip(sigmas) {
            channels[k].sigma = Some(sigma);
        }
        Model {
            channels,
            params,
            sensor_channels: self.sensor_channels.clone(),
            motor_channels: self.motor_channels.clone(),
            store: Arc::new(self.store.without(left_out)),
            limits: self.limits,
        }
    }

    /// Sets the σ of every sensor channel (one value per sensor channel, in order),
    /// checked as the channels of [`Model::new`] are; on error nothing changes.
    /// Existing replays keep theirs.
    pub fn set_sigmas(&mut self, sigmas: &[f64]) -> Result<()> {
        if sigmas.len() != self.sensor_count() {
            return Err(Error::size(format!(
                "{} sigma values for {} sensor channels",
                sigmas.len(),
                self.sensor_count()
            )));
        }
        let mut channels = self.channels.clone();
        for (&k, &sigma) in self.sensor_channels.iter().zip(sigmas) {
            channels[k].sigma = Some(sigma);
        }
        if let Some(problem) = channel_problems(&channels).into_iter().next() {
            return Err(problem);
        }
        self.channels = channels;
        Ok(())
    }

    /// The σ of every sensor channel, in order (raw units).
    pub fn sigmas(&self) -> Vec<f64> {
        self.sensor_channels()
            .iter()
            .map(|c| c.sigma.expect("sensor channels have a sigma"))
            .collect()
    }
}

/// The store to change: the model's own, or a copy when replays share it (made with
/// fallible allocations, so that memory that cannot be had is an error).
fn writable(store: &mut Arc<DemoStore>) -> Result<&mut DemoStore> {
    if Arc::get_mut(store).is_none() {
        *store = Arc::new(store.try_clone()?);
    }
    Ok(Arc::get_mut(store).expect("the store was just copied"))
}

impl TryFrom<DemoSet> for Model {
    type Error = Error;

    /// [`Model::from_demo_set`].
    fn try_from(demo_set: DemoSet) -> Result<Self> {
        Model::from_demo_set(demo_set)
    }
}

/// Reads the model of a demo-set file with the default [`Limits`]; `{"file": …}`
/// entries resolve relative to its folder.
pub fn load_file(path: &Path) -> Result<Model> {
    load_file_with_limits(path, &Limits::default())
}

/// Reads the model of a demo-set file, refusing it (and its CSV files) beyond `limits`
/// ([`demo_set::read_file_with_limits`]); its replays are made under `limits` too. The
/// demonstrations are stored as they are read: loading holds little more than the
/// model does.
///
/// ```
/// use btr::{ErrorKind, Limits};
/// let dir = tempfile::tempdir()?;
/// let path = dir.path().join("demos.json");
/// std::fs::write(&path, r#"{"channels": [
///     {"name": "d", "kind": "sensor", "min": 0, "max": 1, "sigma": 0.1},
///     {"name": "v", "kind": "motor", "min": 0, "max": 1}],
///   "demos": [{"sensors": [[0], [1]], "motors": [[1], [0]]},
///             {"sensors": [[1], [0]], "motors": [[0], [1]]}]}"#)?;
/// let model = btr::model::load_file_with_limits(&path, &Limits::default())?;
/// assert_eq!(model.demo_count(), 2);
/// let one_demo = Limits { max_demos: 1, ..Limits::default() };
/// let error = btr::model::load_file_with_limits(&path, &one_demo).unwrap_err();
/// assert_eq!(error.kind(), ErrorKind::Parse);
/// assert!(error.message().contains("max_demos"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn load_file_with_limits(path: &Path, limits: &Limits) -> Result<Model> {
    Model::from_parts(demo_set::model_parts(Source::File(path), limits)?)
}

/// Parses the model of a demo-set document with the default [`Limits`]. `origin` names
/// it in errors; `dir` resolves CSV files.
pub fn load_str(text: &str, origin: Option<&Path>, dir: &Path) -> Result<Model> {
    load_str_with_limits(text, origin, dir, &Limits::default())
}

/// Parses the model of a demo-set document under `limits` (its CSV files too).
pub fn load_str_with_limits(
    text: &str,
    origin: Option<&Path>,
    dir: &Path,
    limits: &Limits,
) -> Result<Model> {
    let source = Source::Text { text, origin, dir };
    Model::from_parts(demo_set::model_parts(source, limits)?)
}

/// A demo-set file read to the end (`btr check`): the model, when the channels and
/// parameters make one (with every demonstration that loads), and every problem found.
#[derive(Debug)]
pub struct Checked {
    /// The model; `None` when the channels or the parameters are invalid.
    pub model: Option<Model>,
    /// Every problem, part by part: top level, channels, params, demos (see
    /// [`demo_set::check_file`]); past the first [`demo_set::MAX_LISTED`] of a part,
    /// one entry saying how many more.
    pub problems: Vec<Error>,
    /// How many problems were found, those past the first [`demo_set::MAX_LISTED`] of
    /// a part included: `problems.len()` when none was left out.
    pub found: usize,
}

/// Reads a demo-set file to the end under the default [`Limits`], collecting every
/// problem instead of stopping at the first ([`demo_set::check_file`]), into a model.
/// Only a file that cannot be read, or is not JSON of the demo-set shape, is an error.
pub fn check_file(path: &Path) -> Result<Checked> {
    check_file_with_limits(path, &Limits::default())
}

/// [`check_file`] under `limits`.
pub fn check_file_with_limits(path: &Path, limits: &Limits) -> Result<Checked> {
    let (parts, mut problems, mut found) = demo_set::check_model_parts(path, limits)?;
    let model = match parts.map(Model::from_parts).transpose() {
        Ok(model) => model,
        Err(problem) => {
            problems.push(problem);
            found += 1;
            None
        }
    };
    Ok(Checked {
        model,
        problems,
        found,
    })
}
