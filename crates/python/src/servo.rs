//! `amca.Controller` (the scenario's law, state and desired path, one measurement at a
//! time: `scenario::DynServo`), its per-step result `amca.Step`, and `amca.Plant` (the
//! scenario's true arm, amplifiers and camera: `sim::TruePlant`), so that a Python loop
//! can reproduce the simulator or drive another plant.

use crate::{ScenarioError, load_scenario};
use amca::Measurement;
use nalgebra::Vector2;
use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::exceptions::{PyKeyError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use std::sync::{Arc, Mutex, MutexGuard};

/// Two floats from a float64 numpy array, a tuple or list of two floats (fast paths), or
/// any sequence of two numbers.
#[inline]
fn two(v: &Bound<'_, PyAny>, what: &str) -> PyResult<Vector2<f64>> {
    if let Ok(a) = v.cast::<PyArray1<f64>>() {
        // Element reads without taking a numpy borrow (a borrow costs more than the law).
        if a.len() == 2
            && let (Some(x), Some(y)) = (a.get_owned([0]), a.get_owned([1]))
        {
            return Ok(Vector2::new(x, y));
        }
    } else if let Ok(t) = v.cast::<PyTuple>() {
        if t.len() == 2
            && let (Ok(x), Ok(y)) = (
                t.get_borrowed_item(0).and_then(|i| i.extract::<f64>()),
                t.get_borrowed_item(1).and_then(|i| i.extract::<f64>()),
            )
        {
            return Ok(Vector2::new(x, y));
        }
    } else if let Ok(l) = v.cast::<PyList>()
        && l.len() == 2
        && let (Ok(x), Ok(y)) = (
            l.get_item(0).and_then(|i| i.extract::<f64>()),
            l.get_item(1).and_then(|i| i.extract::<f64>()),
        )
    {
        return Ok(Vector2::new(x, y));
    }
    let [a, b]: [f64; 2] = v
        .extract()
        .map_err(|_| PyValueError::new_err(format!("{what}: expected two numbers")))?;
    Ok(Vector2::new(a, b))
}

/// Where each signal sits in a step's flat value buffer: (name, start, len).
type Layout = Arc<Vec<(&'static str, usize, usize)>>;

/// The scenario's control law, its state and the desired path, one measurement at a time:
/// to drive a real robot, MuJoCo or PyBullet with the law the simulator runs.
///
/// `Controller(scenario=None, overrides=None)` takes a scenario as `amca.run` does (path,
/// TOML text or dict; the law, gains, camera belief and task come from it).
/// `step(t, q, qd, y, frame_time)` returns an `amca.Step` (`.volts` to apply, and every
/// signal of the law by name); `reset()` starts over; `state`, `theta_hat` and `period`
/// are readable. Call `step` once per control period h with the newest frame held:
///
///     ctl = amca.Controller("scenarios/paper.toml")
///     out = ctl.step(t, q, qd, y, frame_time)
///     apply(out.volts)            # V, saturated at amplifier.v_max
///     out["s"], out.theta_hat     # the sliding surface, the estimate after the update
///
/// The first step's y starts the desired path (a quintic to the scenario's target over
/// task.t_f). Bad input raises amca.ScenarioError.
#[pyclass(module = "amca", name = "Controller")]
pub struct Controller {
    // A Mutex makes the class Sync (Python objects may be shared between threads); the
    // `&mut self` methods reach the servo with `get_mut`, without locking.
    servo: Mutex<Box<dyn scenario::DynServo>>,
    layout: Layout,
    values: usize,
    period: f64,
    steps: u64,
    /// The scenario's camera: a feature outside its sensor is no measurement.
    camera: camera_model::Camera,
    /// The time of the last step (a step's t may not go back).
    last_t: Option<f64>,
}

impl Controller {
    fn locked(&self) -> MutexGuard<'_, Box<dyn scenario::DynServo>> {
        self.servo.lock().unwrap_or_else(|p| p.into_inner())
    }
}

#[pymethods]
impl Controller {
    #[new]
    #[pyo3(signature = (scenario=None, overrides=None))]
    fn new(
        py: Python<'_>,
        scenario: Option<&Bound<'_, PyAny>>,
        overrides: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let sc = load_scenario(py, scenario, overrides)?.1;
        let servo = sc
            .servo()
            .map_err(|e| ScenarioError::new_err(format!("the scenario's controller: {e}")))?;
        Ok(Self {
            servo: Mutex::new(servo),
            layout: Arc::new(Vec::new()),
            values: 0,
            period: sc.period(),
            steps: 0,
            camera: *sc.camera(),
            last_t: None,
        })
    }

    /// One control step: the command and every signal at this instant.
    ///
    /// t: time of this control instant (s); q, qd: joint positions (rad) and velocities
    /// (rad/s) from the encoders; y: the latest image feature (px), held between frames;
    /// frame_time: when that frame was captured (s, ≤ t). The desired path starts at the
    /// first step's y. Raises ValueError on bad input (not two numbers, non-finite values, a
    /// t before the last step's, a frame_time after t, a y outside the camera's sensor, a
    /// singular arm configuration), naming it; the law's state is then not advanced.
    #[pyo3(signature = (t, q, qd, y, frame_time))]
    fn step(
        &mut self,
        t: f64,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        y: &Bound<'_, PyAny>,
        frame_time: f64,
    ) -> PyResult<Step> {
        let bad = |msg: String| Err(PyValueError::new_err(msg));
        if !t.is_finite() {
            return bad(format!("t: {t} is not a finite time"));
        }
        if let Some(last) = self.last_t
            && t < last
        {
            return bad(format!("t: {t} s is before the last step's {last} s"));
        }
        if !(frame_time.is_finite() && frame_time <= t) {
            return bad(format!(
                "frame_time: {frame_time} s must be finite and not after t = {t} s"
            ));
        }
        let m = Measurement {
            t,
            q: two(q, "q")?,
            qd: two(qd, "qd")?,
            y: two(y, "y")?,
            frame_time,
        };
        if m.y.iter().all(|v| v.is_finite()) && !self.camera.contains(&m.y) {
            return bad(format!(
                "y: ({}, {}) px is outside the camera's sensor",
                m.y[0], m.y[1]
            ));
        }
        let mut data = Vec::with_capacity(self.values);
        let mut layout = Vec::with_capacity(self.layout.len());
        let servo = self.servo.get_mut().unwrap_or_else(|p| p.into_inner());
        let cmd = servo.step(&m, &mut |name, vals| {
            layout.push((name, data.len(), vals.len()));
            data.extend_from_slice(vals);
        });
        let cmd = cmd.map_err(|e| PyValueError::new_err(e.to_string()))?;
        // One law always reports the same signals: share the layout between steps.
        if *self.layout != layout {
            self.layout = Arc::new(layout);
        }
        self.values = data.len();
        self.steps += 1;
        self.last_t = Some(t);
        Ok(Step {
            t,
            volts: [cmd.volts[0], cmd.volts[1]],
            volts_unsaturated: [cmd.volts_unsaturated[0], cmd.volts_unsaturated[1]],
            saturated: cmd.saturated,
            reference: [
                cmd.reference.y_d[0],
                cmd.reference.y_d[1],
                cmd.reference.y_dot_d[0],
                cmd.reference.y_dot_d[1],
                cmd.reference.y_ddot_d[0],
                cmd.reference.y_ddot_d[1],
            ],
            theta_hat: servo.parameters().to_vec(),
            layout: Arc::clone(&self.layout),
            data,
        })
    }

    /// Back to the initial state (θ̂(0), σ = 0, no s(0)); the desired path is forgotten and
    /// restarts at the next step's y.
    fn reset(&mut self) {
        self.servo
            .get_mut()
            .unwrap_or_else(|p| p.into_inner())
            .reset();
        self.steps = 0;
        self.last_t = None;
    }

    /// The current parameter estimate θ̂ (after the last step's update; the fixed estimate
    /// of a non-adaptive law), as a new numpy array.
    #[getter]
    fn theta_hat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.locked().parameters())
    }

    /// The controller's state as a dict: `theta_hat` (numpy array) and `steps` (steps
    /// taken since construction or the last reset).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("theta_hat", self.theta_hat(py))?;
        d.set_item("steps", self.steps)?;
        Ok(d)
    }

    /// The control period h of the scenario, s.
    #[getter]
    fn period(&self) -> f64 {
        self.period
    }

    fn __repr__(&self) -> String {
        format!(
            "<amca.Controller: {} steps, {} parameters, h = {} s>",
            self.steps,
            self.locked().parameters().len(),
            self.period
        )
    }
}

/// What one `Controller.step` returns: the command and every signal of the law.
///
/// `volts` (saturated), `volts_unsaturated`, `saturated`, `y_d`, `y_dot_d`, `y_ddot_d`,
/// `theta_hat` (after this step's update); `step[name]` is a signal (numpy array) by its
/// name in the law (`s`, `s1`, `sigma`, `q_dot_r`, `s_r`, `theta_hat_dot`, ...);
/// `keys()` lists them and `signals` is all of them as a dict.
#[pyclass(module = "amca", name = "Step", frozen)]
pub struct Step {
    t: f64,
    volts: [f64; 2],
    volts_unsaturated: [f64; 2],
    saturated: [bool; 2],
    reference: [f64; 6],
    theta_hat: Vec<f64>,
    layout: Layout,
    data: Vec<f64>,
}

impl Step {
    fn signal(&self, name: &str) -> Option<&[f64]> {
        self.layout
            .iter()
            .find(|(n, _, _)| *n == name)
            .map(|&(_, s, l)| &self.data[s..s + l])
    }
}

#[pymethods]
impl Step {
    /// The time of this control instant, s.
    #[getter]
    fn t(&self) -> f64 {
        self.t
    }
    /// The command after saturation, V (apply this).
    #[getter]
    fn volts<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.volts)
    }
    /// The command before saturation, V.
    #[getter]
    fn volts_unsaturated<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.volts_unsaturated)
    }
    /// Whether each axis saturated.
    #[getter]
    fn saturated(&self) -> (bool, bool) {
        (self.saturated[0], self.saturated[1])
    }
    /// y_d, px.
    #[getter]
    fn y_d<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.reference[0..2])
    }
    /// ẏ_d, px/s.
    #[getter]
    fn y_dot_d<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.reference[2..4])
    }
    /// ÿ_d, px/s².
    #[getter]
    fn y_ddot_d<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.reference[4..6])
    }
    /// θ̂ after this step's update (the fixed estimate of a non-adaptive law).
    #[getter]
    fn theta_hat<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.theta_hat)
    }
    /// Every signal of the law, name → numpy array.
    #[getter]
    fn signals<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for &(name, s, l) in self.layout.iter() {
            d.set_item(name, PyArray1::from_slice(py, &self.data[s..s + l]))?;
        }
        Ok(d)
    }
    /// The names of the law's signals.
    fn keys(&self) -> Vec<&'static str> {
        self.layout.iter().map(|(n, _, _)| *n).collect()
    }
    fn __contains__(&self, name: &str) -> bool {
        self.signal(name).is_some() || matches!(name, "volts" | "y_d" | "y_dot_d" | "y_ddot_d")
    }
    /// A signal by name (also `volts`, `volts_unsaturated`, `y_d`, `y_dot_d`, `y_ddot_d`).
    fn __getitem__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        if let Some(v) = self.signal(name) {
            return Ok(PyArray1::from_slice(py, v));
        }
        match name {
            "volts" => Ok(self.volts(py)),
            "volts_unsaturated" => Ok(self.volts_unsaturated(py)),
            "y_d" => Ok(self.y_d(py)),
            "y_dot_d" => Ok(self.y_dot_d(py)),
            "y_ddot_d" => Ok(self.y_ddot_d(py)),
            _ => Err(PyKeyError::new_err(format!(
                "{name:?} is not a signal of this law; signals: {}",
                self.keys().join(", ")
            ))),
        }
    }
    fn __repr__(&self) -> String {
        format!(
            "<amca.Step t = {} s: volts = [{}, {}], {} signals>",
            self.t,
            self.volts[0],
            self.volts[1],
            self.layout.len()
        )
    }
}

/// (q, q̇) as two numpy arrays.
type JointArrays<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// The scenario's true plant: arm (true θ), amplifiers (τ = K_a V) and disturbances,
/// integrated exactly as the simulator does, and the true camera.
#[pyclass(module = "amca", name = "Plant")]
pub struct Plant {
    sc: scenario::Scenario,
}

#[pymethods]
impl Plant {
    #[new]
    #[pyo3(signature = (scenario=None, overrides=None))]
    fn new(
        py: Python<'_>,
        scenario: Option<&Bound<'_, PyAny>>,
        overrides: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        Ok(Self {
            sc: load_scenario(py, scenario, overrides)?.1,
        })
    }

    /// Integrates (q, qd) over [t0, t0 + h] (h defaults to the control period) with the
    /// command `volts` held, by the simulator's scheme and substeps; returns (q, qd).
    #[pyo3(signature = (q, qd, volts, t0, h=None))]
    fn integrate<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        volts: &Bound<'py, PyAny>,
        t0: f64,
        h: Option<f64>,
    ) -> PyResult<JointArrays<'py>> {
        let mut x = sim::JointState {
            q: two(q, "q")?,
            qd: two(qd, "qd")?,
        };
        let volts = two(volts, "volts")?;
        let scheme = match self.sc.integrator() {
            scenario::Integrator::Euler => sim::Scheme::Euler,
            _ => sim::Scheme::Rk4,
        };
        let h = h.unwrap_or(self.sc.period());
        self.sc
            .plant()
            .integrate(&mut x, &volts, t0, h, self.sc.substeps(), scheme)
            .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        Ok((
            PyArray1::from_slice(py, x.q.as_slice()),
            PyArray1::from_slice(py, x.qd.as_slice()),
        ))
    }

    /// The true projection y of the arm's tip at q (px), as the simulator's camera sees it
    /// (before noise and quantisation).
    fn camera<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = two(q, "q")?;
        let y = self
            .sc
            .camera()
            .project(&self.sc.geometry().forward_kinematics(&q));
        Ok(PyArray1::from_slice(py, y.as_slice()))
    }

    /// q(0), rad.
    #[getter]
    fn q0<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.sc.q0().as_slice())
    }
    /// q̇(0), rad/s.
    #[getter]
    fn qd0<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.sc.qd0().as_slice())
    }
    /// The control period h, s.
    #[getter]
    fn period(&self) -> f64 {
        self.sc.period()
    }
    /// The number of control steps of the scenario's duration.
    #[getter]
    fn steps(&self) -> u64 {
        self.sc.steps()
    }
    /// The camera's frame rate, Hz.
    #[getter]
    fn frame_rate(&self) -> f64 {
        self.sc.frame_rate()
    }
    /// The true base parameters θ.
    #[getter]
    fn theta<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.sc.theta().as_slice())
    }
}
