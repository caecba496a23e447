//! The model: channels, parameters and demonstrations (SPEC §2, §3, §8).

use crate::channel::{Channel, ChannelKind};
use crate::demonstration::{DemoStore, Demonstration};
use crate::error::{Error, Result};
use crate::limits::Limits;
use crate::params::Params;
use crate::window::TimeWindow;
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
    /// A model without demonstrations. Checks the channels (SPEC §2: unique names, at
    /// least one sensor and one motor, valid ranges) and the parameters (SPEC §8).
    pub fn new(channels: Vec<Channel>, params: Params) -> Result<Self> {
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
        check_params(&params)?;
        let store = DemoStore::new(sensor_channels.len(), motor_channels.len());
        Ok(Model {
            channels,
            params,
            sensor_channels,
            motor_channels,
            store: Arc::new(store),
            limits: Limits::default(),
        })
    }

    /// Loads a demo-set file (SPEC §9); CSV demonstrations resolve relative to it.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        crate::io::demo_set::load_file(path.as_ref())
    }

    /// Parses a demo-set JSON document (SPEC §9); `{"file": …}` demonstrations resolve
    /// relative to the current directory.
    pub fn from_json(json: &str) -> Result<Self> {
        crate::io::demo_set::load_str(json, None, Path::new("."))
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

    /// Adds one demonstration. Replays made before keep the demonstrations they had.
    /// On error the model is unchanged.
    pub fn add_demo(&mut self, demo: Demonstration) -> Result<()> {
        let pick = |indices: &[usize]| -> Vec<Channel> {
            indices.iter().map(|&i| self.channels[i].clone()).collect()
        };
        let (sensors, motors) = (pick(&self.sensor_channels), pick(&self.motor_channels));
        let (sensors, motors): (Vec<&Channel>, Vec<&Channel>) =
            (sensors.iter().collect(), motors.iter().collect());
        demo.validate(&sensors, &motors)
            .map_err(|e| e.context(format!("demonstration {}", self.store.demos.len())))?;
        Arc::make_mut(&mut self.store).push(&demo, &sensors, &motors);
        Ok(())
    }

    /// Replaces the parameters (checked first; on error nothing changes). Existing
    /// replays keep theirs.
    pub fn set_params(&mut self, params: Params) -> Result<()> {
        check_params(&params)?;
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

    /// Bytes of recorded values held by the model.
    pub fn data_bytes(&self) -> usize {
        self.store.bytes()
    }

    /// The model as a demo-set JSON document with inline demonstrations.
    pub fn to_json_string(&self) -> String {
        crate::io::demo_set::to_json(self).to_string()
    }

    pub(crate) fn store(&self) -> &Arc<DemoStore> {
        &self.store
    }
}

/// Every problem of a model's channels (SPEC §2), in order: each channel's own rules,
/// unique names, at least one sensor and one motor.
pub(crate) fn channel_problems(channels: &[Channel]) -> Vec<Error> {
    let mut problems = Vec::new();
    for (index, channel) in channels.iter().enumerate() {
        if let Err(e) = channel.validate() {
            problems.push(e.context(format!("channels[{index}]")));
        }
        if let Some(first) = channels[..index]
            .iter()
            .position(|c| c.name == channel.name)
        {
            problems.push(Error::invalid(format!(
                "channels[{index}]: duplicate channel name '{}' (also channels[{first}])",
                channel.name
            )));
        }
    }
    for (kind, name) in [
        (ChannelKind::Sensor, "sensor"),
        (ChannelKind::Motor, "motor"),
    ] {
        if !channels.iter().any(|c| c.kind == kind) {
            problems.push(Error::invalid(format!("channels: no {name} channel")));
        }
    }
    problems
}

fn check_params(params: &Params) -> Result<()> {
    params.validate()?;
    TimeWindow::new(params.theta_tau, params.oversampling, params.window_cut)?;
    Ok(())
}
