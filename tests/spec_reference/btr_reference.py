"""A second, independent reading of docs/SPEC.md: Bayesian Trajectory Replay in plain Python.

Written from the specification alone (standard library only), to be compared with the
library step by step (`differential.py`) and with the golden cases. Every function names
the SPEC section it implements. Clarity over speed: the state is a list of cells per
demonstration, and every quantity is computed the way the SPEC states it.

The likelihood of a sample is a product over sensors (§6) that can be far below the
smallest double (four sensors at the ε floor: 1e-600). Since step 1 of §7 divides the
state by its total straight away, any common factor cancels; the update is therefore
done in logarithms, shifted by the largest term. A step is degenerate only when the
total is zero in exact arithmetic: every cell holding mass has a likelihood of 0.

The segment densities are the SPEC's formulas as written, differences of erf (or atan)
values. Far in a tail both values round alike and the difference is cancellation noise;
golden case-34 (checked against the authors' implementation) depends on that noise, so
it is kept, not replaced by the more accurate difference of erfc values.
"""

import csv
import json
import math
import os


class SpecError(Exception):
    """An input that SPEC.md says must be rejected (§2, §6, §8, §9)."""


class NoDemonstrationsError(SpecError):
    """A replay made from a model without demonstrations (§9)."""


class DegenerateError(SpecError):
    """A step whose normalisation total is 0, not finite or NaN (§7, step 1)."""


# §8: name -> default.
DEFAULT_PARAMS = {
    "theta_tau": 0.3,
    "theta_i": 1e-8,
    "alpha": 0.01,
    "oversampling": 3,
    "window_cut": 0.02,
    "end_steps": 10,
    "end_probability": 0.9,
    "obs_epsilon": 1e-150,
    "normalization": "range",
    "observation_model": "gaussian",
    "command_mode": "mean",
    "threads": 1,
    "lost_threshold": None,
    "lost_window": 5,
    "lost_hysteresis": 1.0,
    "lost_level": 0.01,
    "lost_margin": 1.5,
}


def _is_number(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _finite_number(value, where):
    """§9: values that are not finite numbers (NaN, inf, 1e400) are rejected."""
    if not _is_number(value) or not math.isfinite(value):
        raise SpecError(f"{where}: {value!r} is not a finite number")
    return float(value)


def _integer(value):
    return _is_number(value) and math.isfinite(value) and float(value).is_integer()


def _known_keys(raw, known, where):
    """§9: a key the loader does not know is an error (the closest key is the library's
    courtesy; the reference only refuses)."""
    for key in raw:
        if key not in known:
            raise SpecError(f"{where}: unknown key {key!r}")


# ---------------------------------------------------------------------------
# §8 Parameters


def validate_params(raw):
    """§8: every key optional; an invalid value is rejected naming parameter and value."""
    if not isinstance(raw, dict):
        raise SpecError(f"params: expected an object, got {raw!r}")
    params = dict(DEFAULT_PARAMS)
    _known_keys(raw, params, "params")
    params.update(raw)

    def bad(name):
        raise SpecError(f"params.{name}: invalid value {params[name]!r}")

    def number(name):
        value = params[name]
        if not _is_number(value) or not math.isfinite(value):
            bad(name)
        return float(value)

    if not number("theta_tau") > 0:
        bad("theta_tau")
    if not 0 <= number("theta_i") <= 1:
        bad("theta_i")
    if not 0 <= number("alpha") <= 1:
        bad("alpha")
    if not 0 < number("window_cut") < 1:
        bad("window_cut")
    if not 0 < number("end_probability") <= 1:
        bad("end_probability")
    if not number("obs_epsilon") >= 0:
        bad("obs_epsilon")
    if not number("lost_hysteresis") >= 0:
        bad("lost_hysteresis")
    if not 0 < number("lost_level") < 1:
        bad("lost_level")
    if not number("lost_margin") >= 0:
        bad("lost_margin")
    if params["lost_threshold"] is not None:
        params["lost_threshold"] = number("lost_threshold")  # §8: finite, or none
    for name, least in (("oversampling", 1), ("end_steps", 1), ("threads", 0), ("lost_window", 1)):
        if not _integer(params[name]) or params[name] < least:
            bad(name)
        params[name] = int(params[name])
    if params["lost_window"] > 1000:
        bad("lost_window")
    for name, allowed in (
        ("normalization", ("range", "none")),
        ("observation_model", ("gaussian", "cauchy")),
        ("command_mode", ("mean",)),
    ):
        if params[name] not in allowed:
            bad(name)
    for name in ("theta_tau", "theta_i", "alpha", "window_cut", "end_probability", "obs_epsilon",
                 "lost_hysteresis", "lost_level", "lost_margin"):
        params[name] = float(params[name])
    return params


# ---------------------------------------------------------------------------
# §2 Channels and normalisation


class Channel:
    """§2: {name, kind, min, max, sigma, weight}."""

    def __init__(self, raw, where):
        if not isinstance(raw, dict):
            raise SpecError(f"{where}: expected an object")
        _known_keys(raw, ("name", "kind", "min", "max", "sigma", "weight"), where)
        self.name = raw.get("name")
        if not isinstance(self.name, str):
            raise SpecError(f"{where}.name: expected a string")
        self.kind = raw.get("kind")
        if self.kind not in ("sensor", "motor"):
            raise SpecError(f"{where}.kind: unknown kind {self.kind!r}")
        self.min = _finite_number(raw.get("min"), f"{where}.min")
        self.max = _finite_number(raw.get("max"), f"{where}.max")
        if not self.min < self.max:
            raise SpecError(f"{where}: min {self.min} is not below max {self.max}")
        self.sigma = None
        self.weight = 1.0
        if self.kind == "sensor":
            self.sigma = _finite_number(raw.get("sigma"), f"{where}.sigma")
            if not self.sigma > 0:
                raise SpecError(f"{where}.sigma: {self.sigma} is not > 0")
            if raw.get("weight") is not None:
                self.weight = _finite_number(raw["weight"], f"{where}.weight")
                if not self.weight >= 0:
                    raise SpecError(f"{where}.weight: {self.weight} is not >= 0")

    def clamp(self, x):
        """§2: values are clamped to [min, max] before use."""
        return min(max(x, self.min), self.max)

    def normalise(self, x, normalization):
        """§2: a clamped sensor value in the units the observation model uses."""
        x = self.clamp(x)
        if normalization == "range":
            return (x - self.min) * 2 / (self.max - self.min) - 1
        return x

    def normalised_sigma(self, normalization):
        if normalization == "range":
            return self.sigma * 2 / (self.max - self.min)
        return self.sigma

    def sensor_range(self, normalization):
        """§2: R_k, 2 under `range`, max − min under `none`."""
        return 2.0 if normalization == "range" else self.max - self.min


# ---------------------------------------------------------------------------
# §9 Files


class Demonstration:
    """§3: L ≥ 2 samples of n_s sensor values and n_m motor values (raw units)."""

    def __init__(self, sensors, motors, where):
        if len(sensors) != len(motors):
            raise SpecError(f"{where}: {len(sensors)} sensor rows but {len(motors)} motor rows")
        if len(sensors) < 2:
            raise SpecError(f"{where}: {len(sensors)} samples, at least 2 are needed")
        self.sensors = sensors
        self.motors = motors


def _rows(raw, width, where):
    if not isinstance(raw, list):
        raise SpecError(f"{where}: expected a list of rows")
    rows = []
    for r, row in enumerate(raw):
        if not isinstance(row, list) or len(row) != width:
            raise SpecError(f"{where}[{r}]: expected a row of {width} values")
        rows.append([_finite_number(v, f"{where}[{r}][{c}]") for c, v in enumerate(row)])
    return rows


def _demo_from_csv(path, sensor_names, motor_names):
    """§9 demo CSV: header naming columns, matched to channels by name; others ignored."""
    try:
        with open(path, newline="") as f:
            table = list(csv.reader(f))
    except OSError as e:
        raise SpecError(f"{path}: {e}") from e
    if not table:
        raise SpecError(f"{path}: no header row")
    header = table[0]
    columns = {}
    for name in sensor_names + motor_names:
        if name not in header:
            raise SpecError(f"{path}: no column for channel {name!r}")
        if header.count(name) > 1:
            raise SpecError(f"{path}: two columns for channel {name!r}")
        columns[name] = header.index(name)
    sensors, motors = [], []
    for line, row in enumerate(table[1:], start=2):
        if len(row) != len(header):
            raise SpecError(f"{path}: line {line}: {len(row)} fields, the header has {len(header)}")

        def value(name):
            text = row[columns[name]]
            try:
                x = float(text)
            except ValueError:
                raise SpecError(f"{path}: line {line}, column {name}: {text!r} is not a number")
            return _finite_number(x, f"{path}: line {line}, column {name}")

        sensors.append([value(n) for n in sensor_names])
        motors.append([value(n) for n in motor_names])
    return Demonstration(sensors, motors, path)


class Model:
    """A demo set (§9): channels, parameters and demonstrations."""

    def __init__(self, channels, params, demos):
        self.channels = channels
        self.sensors = [c for c in channels if c.kind == "sensor"]
        self.motors = [c for c in channels if c.kind == "motor"]
        self.params = params
        self.demos = demos


def load_demo_set(path):
    """§9: the demo-set file (a case file is one too). Returns (model, raw JSON)."""
    try:
        with open(path) as f:
            raw = json.load(f)
    except (OSError, ValueError) as e:
        raise SpecError(f"{path}: {e}") from e
    if not isinstance(raw, dict):
        raise SpecError(f"{path}: expected a JSON object")
    _known_keys(
        raw,
        ("channels", "params", "demos", "observations", "expected", "name", "description"),
        path,
    )
    if not isinstance(raw.get("channels"), list):
        raise SpecError(f"{path}: channels: expected a list")
    channels = [Channel(c, f"{path}: channels[{k}]") for k, c in enumerate(raw["channels"])]
    names = [c.name for c in channels]
    for name in names:
        if names.count(name) > 1:
            raise SpecError(f"{path}: duplicate channel name {name!r}")
    sensor_names = [c.name for c in channels if c.kind == "sensor"]
    motor_names = [c.name for c in channels if c.kind == "motor"]
    if not sensor_names or not motor_names:
        raise SpecError(f"{path}: a demo set needs a sensor and a motor channel")
    params = validate_params(raw.get("params", {}))
    demos = []
    for i, d in enumerate(raw.get("demos", [])):
        where = f"{path}: demos[{i}]"
        if isinstance(d, dict):
            _known_keys(d, ("name", "sensors", "motors", "file"), where)
        if isinstance(d, dict) and "file" in d:
            csv_path = os.path.join(os.path.dirname(os.path.abspath(path)), d["file"])
            demos.append(_demo_from_csv(csv_path, sensor_names, motor_names))
        elif isinstance(d, dict):
            sensors = _rows(d.get("sensors"), len(sensor_names), f"{where}.sensors")
            motors = _rows(d.get("motors"), len(motor_names), f"{where}.motors")
            demos.append(Demonstration(sensors, motors, where))
        else:
            raise SpecError(f"{where}: expected an object")
    return Model(channels, params, demos), raw


def parse_observation(raw, n_sensors, where="observation"):
    """§6: a list of n_s readings; null (or NaN) is a missing reading, ±∞ an error."""
    if not isinstance(raw, list) or len(raw) != n_sensors:
        raise SpecError(f"{where}: expected {n_sensors} readings")
    readings = []
    for k, v in enumerate(raw):
        if v is None or (_is_number(v) and math.isnan(v)):
            readings.append(None)
        elif _is_number(v) and math.isfinite(v):
            readings.append(float(v))
        else:
            raise SpecError(f"{where}[{k}]: {v!r} is not a reading")
    return readings


# ---------------------------------------------------------------------------
# §4 Time transition


def log_normal_density(x, theta_tau):
    """§4: f(x), log-normal with log-mean 0 and log-std θ_τ."""
    return math.exp(-(math.log(x) ** 2) / (2 * theta_tau**2)) / (
        x * theta_tau * math.sqrt(2 * math.pi)
    )


def time_window(theta_tau, oversampling, window_cut):
    """§4: w[0] = 0, w[j] = f(j / C_r) for j = 1..C_r, then on while the last is > C_w·mode."""
    mode = log_normal_density(math.exp(-(theta_tau**2)), theta_tau)
    w = [0.0] + [
        log_normal_density(j / oversampling, theta_tau) for j in range(1, oversampling + 1)
    ]
    while w[-1] > window_cut * mode:
        w.append(log_normal_density(len(w) / oversampling, theta_tau))
    total = sum(w)
    return [x / total for x in w]


def predict(cells, window):
    """§4: cell c sends p·w[j] to min(c + j, last); mass past the end piles up at the end."""
    last = len(cells) - 1
    moved = [0.0] * len(cells)
    for c, p in enumerate(cells):
        if p == 0.0:
            continue
        for j, w in enumerate(window):
            moved[min(c + j, last)] += p * w
    return moved


# ---------------------------------------------------------------------------
# §5 Jumps


def jumped_masses(masses, theta_i):
    """§5: (T·m)_i, T[i][i] = 1 − θ_I and T[i][j] = θ_I/(N − 1); T = [1] for N = 1.

    Taken as the matrix product, not the SPEC's O(N) rearrangement
    (1 − θ_I − θ_I/(N−1))·m_i + θ_I/(N−1)·Σm, which cancels when θ_I is near 1:
    with θ_I = 1, N = 2 and m = [1, 2e-19] it gives (T·m)_0 = −1 + 1 = 0, not 2e-19.
    """
    n = len(masses)
    if n == 1:
        return list(masses)
    off = theta_i / (n - 1)
    return [
        (1 - theta_i) * m + off * sum(other for j, other in enumerate(masses) if j != i)
        for i, m in enumerate(masses)
    ]


# ---------------------------------------------------------------------------
# §6 Observation model


def segment(a, b, z, sigma, model):
    """§6 seg(a, b): half the average of the noise density over the segment a→b."""
    if abs(b - a) < 1e-150:
        if model == "gaussian":
            density = math.exp(-((a - z) ** 2) / (2 * sigma**2)) / (sigma * math.sqrt(2 * math.pi))
        else:
            density = 1 / (math.pi * sigma * (1 + ((a - z) / sigma) ** 2))
        return density / 2
    if model == "gaussian":
        s = math.sqrt(2) * sigma
        return (math.erf((b - z) / s) - math.erf((a - z) / s)) / (4 * (b - a))
    return (math.atan((b - z) / sigma) - math.atan((a - z) / sigma)) / (2 * math.pi * (b - a))


def sample_density(values, t, z, sigma, model):
    """§6 d_t: the segments on both sides of sample t; a lone end segment counts twice."""
    if t == 0:
        return 2 * segment(values[0], values[1], z, sigma, model)
    if t == len(values) - 1:
        return 2 * segment(values[t - 1], values[t], z, sigma, model)
    return segment(values[t - 1], values[t], z, sigma, model) + segment(
        values[t], values[t + 1], z, sigma, model
    )


def log_likelihoods(demo_values, readings, sensors, params):
    """§6: ln Π_k factor_k(t) for every sample t of one demonstration.

    demo_values[k] holds the normalised, clamped values of sensor k; readings the
    normalised, clamped observation (None = missing: no factor). factor_k(t) =
    ((1 − α)(d_t + ε) + α / R_k) ^ weight_k; -inf where the likelihood is 0.
    """
    alpha, eps = params["alpha"], params["obs_epsilon"]
    norm, obs_model = params["normalization"], params["observation_model"]
    length = len(demo_values[0])
    logs = [0.0] * length
    for k, channel in enumerate(sensors):
        z = readings[k]
        if z is None or channel.weight == 0:
            continue  # a missing reading, or weight 0 (x^0 = 1): no factor
        sigma = channel.normalised_sigma(norm)
        floor = alpha / channel.sensor_range(norm)
        for t in range(length):
            d = sample_density(demo_values[k], t, z, sigma, obs_model)
            factor = (1 - alpha) * (d + eps) + floor
            logs[t] += channel.weight * math.log(factor) if factor > 0 else -math.inf
    return logs


# ---------------------------------------------------------------------------
# §3, §7 The tracker


class Replay:
    """§3: p(I = i, τ = c) over the L_i·C_r cells of every demonstration."""

    def __init__(self, model):
        if not model.demos:
            raise NoDemonstrationsError("the model has no demonstrations")
        self.model = model
        self.params = p = model.params
        self.window = time_window(p["theta_tau"], p["oversampling"], p["window_cut"])
        norm = p["normalization"]
        # §2: demonstration sensor values normalised and clamped, per sensor; motor values clamped.
        self.sensor_values = [
            [
                [ch.normalise(row[k], norm) for row in demo.sensors]
                for k, ch in enumerate(model.sensors)
            ]
            for demo in model.demos
        ]
        self.motor_values = [
            [[ch.clamp(x) for ch, x in zip(model.motors, row)] for row in demo.motors]
            for demo in model.demos
        ]
        n = len(model.demos)
        c_r = p["oversampling"]
        self.cells = [[1 / n] + [0.0] * (len(d.sensors) * c_r - 1) for d in model.demos]
        self.surprise = 0.0
        self.surprises = []  # §16: s_t of every step whose readings weigh
        self.statistic = 0.0
        self.lost = False

    def observe(self, readings):
        """§7 step 1 (§5, §6): cell (i, c) times jump_i · like_i(c / C_r), then normalise.

        Done in logarithms shifted by the largest term, which cancels in the
        normalisation. A demonstration without mass has no time distribution to
        scale and stays at 0. Sets zero_likelihood when a cell holding mass has a
        likelihood of exactly 0 (possible only with α = 0 and ε = 0).
        """
        p = self.params
        c_r = p["oversampling"]
        z = [
            None if r is None else ch.normalise(r, p["normalization"])
            for ch, r in zip(self.model.sensors, readings)
        ]
        masses = [sum(cells) for cells in self.cells]
        targets = jumped_masses(masses, p["theta_i"])
        terms = []  # per demonstration: ln(p · jump · like) per cell, -inf for 0
        self.zero_likelihood = False
        for i, cells in enumerate(self.cells):
            logs = log_likelihoods(self.sensor_values[i], z, self.model.sensors, p)
            self.zero_likelihood |= any(
                q > 0 and logs[c // c_r] == -math.inf for c, q in enumerate(cells)
            )
            if masses[i] > 0 and targets[i] > 0:
                log_jump = math.log(targets[i]) - math.log(masses[i])
            else:
                log_jump = -math.inf
            terms.append(
                [
                    math.log(q) + log_jump + logs[c // c_r] if q > 0 else -math.inf
                    for c, q in enumerate(cells)
                ]
            )
        top = max(max(t) for t in terms)
        if top == -math.inf or math.isnan(top):
            raise DegenerateError("every cell holding mass has likelihood 0")
        scaled = [[math.exp(x - top) for x in t] for t in terms]
        total = sum(sum(s) for s in scaled)
        if not math.isfinite(total) or total == 0:
            raise DegenerateError(f"normalisation total {total}")
        self.cells = [[x / total for x in s] for s in scaled]
        # §15: s_t = −ln of the normaliser, here e^top · total; 0 when no reading weighs.
        weighs = any(r is not None and ch.weight != 0 for ch, r in zip(self.model.sensors, z))
        self.surprise = -(top + math.log(total)) if weighs else 0.0
        if weighs:
            self.detect(self.surprise)

    def detect(self, surprise):
        """§16: the mean of the last W surprises against h, with hysteresis Δh."""
        p = self.params
        self.surprises.append(surprise)
        last = self.surprises[-p["lost_window"]:]
        self.statistic = sum(last) / len(last)
        h = p["lost_threshold"]
        if h is None:
            return
        if self.lost:
            self.lost = self.statistic > h - p["lost_hysteresis"]
        else:
            self.lost = len(self.surprises) >= p["lost_window"] and self.statistic > h

    def end_probability(self):
        """§7 step 2: mass in the last end_steps samples (end_steps·C_r cells) of every demo."""
        span = self.params["end_steps"] * self.params["oversampling"]
        return sum(sum(cells[-span:]) for cells in self.cells)

    def command(self):
        """§7 step 3, mode `mean`: U = Σ p(i, c) · v_i[c / C_r], raw motor units."""
        c_r = self.params["oversampling"]
        u = [0.0] * len(self.model.motors)
        for i, cells in enumerate(self.cells):
            for c, q in enumerate(cells):
                if q:
                    for m, v in enumerate(self.motor_values[i][c // c_r]):
                        u[m] += q * v
        return u

    def step(self, readings):
        """§7: observe, end test, command, predict; the record §10 prints."""
        self.observe(readings)
        p_trajectory = [sum(cells) for cells in self.cells]
        p_end = self.end_probability()
        record = {
            "p_trajectory": p_trajectory,
            "p_end": p_end,
            "finished": p_end > self.params["end_probability"],
            "command": self.command(),
            "p_last_cell": sum(cells[-1] for cells in self.cells),
            "zero_likelihood": self.zero_likelihood,
            "surprise": self.surprise,
            "lost": self.lost,
            "lost_statistic": self.statistic,
        }
        self.cells = [predict(cells, self.window) for cells in self.cells]
        return record


def replay_case(path):
    """§10 `btr replay CASE.json`, as a list of records; raises SpecError on any error.

    Returns (records, error): the records of the steps done and the error that
    stopped the replay, or None.
    """
    model, raw = load_demo_set(path)
    replay = Replay(model)
    observations = raw.get("observations")
    if not isinstance(observations, list):
        raise SpecError(f"{path}: observations: expected a list")
    readings = [
        parse_observation(o, len(model.sensors), f"{path}: observations[{t}]")
        for t, o in enumerate(observations)
    ]
    records = []
    for r in readings:
        try:
            records.append(replay.step(r))
        except DegenerateError as e:
            return records, e
    return records, None


def close(got, want):
    """§12: |got − want| ≤ 1e-9 + 1e-6·|want|."""
    return abs(got - want) <= 1e-9 + 1e-6 * abs(want)
