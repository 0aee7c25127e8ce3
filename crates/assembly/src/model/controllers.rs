//! `[[controllers]]`: linear feedback controllers K(s) from named plant outputs (sensors) to
//! actuators, closed on the plant like the passive devices.
//!
//! A controller is a state space `ẋ_K = A x_K + B y_s`, `r = C x_K + D y_s` read from matrix
//! files (Matrix Market, OP4 or MATLAB .mat through rotorvib-io's matrix sources): its inputs
//! `y_s` are the measured plant outputs `sensors` in their own quantity (m, m/s or m/s²), its
//! outputs `r` the commands of `actuators`, each a named `[[actuators]]` entry (its force
//! pattern and its dynamics H(s)) or a plant input (the force itself). The forces add to the
//! plant's inputs: `u = +P H(s) K(s) y_s` (positive sign: a velocity feedback `K = −c` is a
//! dashpot). Sensors and actuators need not be collocated.

use super::*;
use crate::diag::Diagnostics;
use crate::schema::ScenarioSpec;
use faer::Mat;
use faer::linalg::solvers::Solve;
use rotorvib_control::ActuatorLag;
use serde::Deserialize;
use std::collections::HashSet;

/// `[[controllers]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Unique name (not shared with a device or an actuator).
    pub name: Spanned<String>,
    /// A (n×n) of K(s): `file.mtx`, `file.op4:NAME` or `file.mat:NAME`, relative to the scenario.
    /// With B and C; all three omitted: a static gain D.
    pub a: Option<Spanned<String>>,
    /// B (n × sensors).
    pub b: Option<Spanned<String>>,
    /// C (actuators × n).
    pub c: Option<Spanned<String>>,
    /// D (actuators × sensors); zero when omitted with A, B and C given.
    pub d: Option<Spanned<String>>,
    /// A MATLAB v5 .mat file with variables A, B, C, D (or D alone), instead of a … d.
    pub mat: Option<Spanned<String>>,
    /// K's inputs: plant outputs measuring motion, in the column order of B and D.
    pub sensors: Vec<Spanned<String>>,
    /// K's outputs: `[[actuators]]` names or plant inputs, in the row order of C and D.
    pub actuators: Vec<Spanned<String>>,
}

/// Where one controller output goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControllerTarget {
    /// A named actuator (index into [`Model::actuators`]): its pattern and dynamics.
    Actuator(usize),
    /// A plant input: the command is the force.
    Input(usize),
}

/// A validated feedback controller.
#[derive(Debug, Clone, PartialEq)]
pub struct Controller {
    /// Name.
    pub name: String,
    /// K(s) = C (sI − A)⁻¹ B + D: `[A, B, C, D]`, SI per the sensors' and forces' units.
    pub system: [Mat<f64>; 4],
    /// Plant output indices of K's inputs.
    pub sensors: Vec<usize>,
    /// K's outputs.
    pub targets: Vec<ControllerTarget>,
}

impl Controller {
    /// K(jω) (actuators × sensors), by one dense solve of `(jωI − A) X = B`.
    ///
    /// # Errors
    /// A message when jω is an eigenvalue of A (the solve is not finite).
    pub fn gain(&self, omega_rad_s: f64) -> Result<Mat<c64>, String> {
        let [a, b, c, d] = &self.system;
        let n = a.nrows();
        let mut k = Mat::from_fn(d.nrows(), d.ncols(), |i, j| c64::new(d[(i, j)], 0.0));
        if n > 0 {
            let s = Mat::from_fn(n, n, |i, j| {
                c64::new(-a[(i, j)], if i == j { omega_rad_s } else { 0.0 })
            });
            let bc = Mat::from_fn(n, b.ncols(), |i, j| c64::new(b[(i, j)], 0.0));
            let x = s.partial_piv_lu().solve(&bc);
            for i in 0..k.nrows() {
                for j in 0..k.ncols() {
                    k[(i, j)] += (0..n).map(|l| x[(l, j)] * c[(i, l)]).sum::<c64>();
                }
            }
        }
        if (0..k.nrows())
            .any(|i| (0..k.ncols()).any(|j| !k[(i, j)].re.is_finite() || !k[(i, j)].im.is_finite()))
        {
            return Err(format!(
                "controller '{}': K(jω) is not finite at ω = {omega_rad_s} rad/s (a pole of K on the axis)",
                self.name
            ));
        }
        Ok(k)
    }

    /// Per output: the plant-input force pattern (n_inputs) and the dynamics H from command to
    /// force.
    pub fn target_patterns(
        &self,
        actuators: &[Actuator],
        n_inputs: usize,
    ) -> Vec<(Vec<c64>, ActuatorLag)> {
        self.targets
            .iter()
            .map(|t| match *t {
                ControllerTarget::Actuator(i) => {
                    (actuators[i].input_pattern(n_inputs), actuators[i].lag)
                }
                ControllerTarget::Input(i) => {
                    let mut e = vec![c64::new(0.0, 0.0); n_inputs];
                    e[i] = c64::new(1.0, 0.0);
                    (e, ActuatorLag::Ideal)
                }
            })
            .collect()
    }

    /// The controller with its actuators' dynamics as one real state space from all `p` plant
    /// outputs to all `m` plant inputs: `[A, B, C, D]` with states `[x_K; x_H…]`, so that the
    /// plant input is `w + C x + D y` (the positive-feedback block of the closed loop).
    pub fn plant_block(&self, actuators: &[Actuator], p: usize, m: usize) -> [Mat<f64>; 4] {
        let [ak, bk, ck, dk] = &self.system;
        let nk = ak.nrows();
        let targets = self.target_patterns(actuators, m);
        let lags: Vec<[Mat<f64>; 4]> = targets.iter().map(|(_, l)| l.realization()).collect();
        let nl: usize = lags.iter().map(|l| l[0].nrows()).sum();
        let n = nk + nl;
        let mut a = Mat::<f64>::zeros(n, n);
        let mut b = Mat::<f64>::zeros(n, p);
        let mut c = Mat::<f64>::zeros(m, n);
        let mut d = Mat::<f64>::zeros(m, p);
        for i in 0..nk {
            for j in 0..nk {
                a[(i, j)] = ak[(i, j)];
            }
            for (s, &o) in self.sensors.iter().enumerate() {
                b[(i, o)] += bk[(i, s)];
            }
        }
        let mut off = nk;
        for (r, ((pattern, _), [al, bl, cl, dl])) in targets.iter().zip(&lags).enumerate() {
            // Lag input: command r = ck x_K + dk y_s; force f = cl x_l + dl r.
            let ns = al.nrows();
            for i in 0..ns {
                for j in 0..ns {
                    a[(off + i, off + j)] = al[(i, j)];
                }
                for j in 0..nk {
                    a[(off + i, j)] += bl[(i, 0)] * ck[(r, j)];
                }
                for (s, &o) in self.sensors.iter().enumerate() {
                    b[(off + i, o)] += bl[(i, 0)] * dk[(r, s)];
                }
            }
            for (inp, e) in pattern.iter().enumerate() {
                if e.re == 0.0 {
                    continue;
                }
                for j in 0..ns {
                    c[(inp, off + j)] += e.re * cl[(0, j)];
                }
                for j in 0..nk {
                    c[(inp, j)] += e.re * dl[(0, 0)] * ck[(r, j)];
                }
                for (s, &o) in self.sensors.iter().enumerate() {
                    d[(inp, o)] += e.re * dl[(0, 0)] * dk[(r, s)];
                }
            }
            off += ns;
        }
        [a, b, c, d]
    }
}

/// Reads one real matrix of a controller.
fn read_real(
    base: &Path,
    spec: &Spanned<String>,
    what: &str,
    d: &mut Diagnostics,
) -> Option<Mat<f64>> {
    let source = match rotorvib_io::MatrixSource::parse(spec.get_ref()) {
        Ok(s) => s.resolve(base),
        Err(e) => {
            d.at(&spec.span(), format!("{what}: {e}"));
            return None;
        }
    };
    let path = source.path.clone();
    match source.read() {
        Ok(rotorvib_io::Matrix::Real(m)) => {
            if (0..m.nrows()).any(|i| (0..m.ncols()).any(|j| !m[(i, j)].is_finite())) {
                d.at(
                    &spec.span(),
                    format!(
                        "{what}: {} holds a value that is not finite",
                        path.display()
                    ),
                );
                return None;
            }
            Some(m)
        }
        Ok(rotorvib_io::Matrix::Complex(_)) => {
            d.at(
                &spec.span(),
                format!(
                    "{what}: {} holds complex values; a controller's realization is real",
                    path.display()
                ),
            );
            None
        }
        Err(e) => {
            d.at(&spec.span(), format!("{what}: {e}"));
            None
        }
    }
}

/// The matrix references of a controller: `(key, reference)` for A, B, C, D as given (a `.mat`
/// file names its variables A, B, C, D).
pub(crate) fn controller_sources(c: &ControllerSpec) -> Vec<(&'static str, Spanned<String>)> {
    let mut out = Vec::new();
    if let Some(m) = &c.mat {
        for key in ["A", "B", "C", "D"] {
            out.push((
                key,
                Spanned::new(m.span(), format!("{}:{key}", m.get_ref())),
            ));
        }
        return out;
    }
    for (key, v) in [("A", &c.a), ("B", &c.b), ("C", &c.c), ("D", &c.d)] {
        if let Some(v) = v {
            out.push((key, v.clone()));
        }
    }
    out
}

pub(crate) fn validate_controllers(
    spec: &ScenarioSpec,
    base: &Path,
    plant: &PlantChannels,
    actuators: &[Actuator],
    d: &mut Diagnostics,
) -> Vec<Controller> {
    let mut out = Vec::new();
    let mut names = HashSet::new();
    for c in &spec.controllers {
        let c = c.get_ref();
        let name = c.name.get_ref();
        let at = c.name.span();
        if !names.insert(name.clone()) {
            d.at(&at, format!("controller '{name}' is defined twice"));
        }
        if spec
            .devices
            .iter()
            .any(|x| x.get_ref().name.get_ref() == name)
            || actuators.iter().any(|x| &x.name == name)
        {
            d.at(
                &at,
                format!("controller '{name}': a device or an actuator has the same name"),
            );
        }
        let mut ok = true;
        let mut sensors = Vec::new();
        for s in &c.sensors {
            match plant.output(s.get_ref()) {
                Some(o)
                    if rotorvib_ss::to_displacement_like(plant.outputs[o].quantity, 1.0)
                        .is_ok() =>
                {
                    sensors.push(o)
                }
                Some(o) => {
                    d.at(
                        &s.span(),
                        format!(
                            "controller '{name}': sensor '{}' measures {:?}, not a motion (displacement, velocity or acceleration)",
                            s.get_ref(),
                            plant.outputs[o].quantity
                        ),
                    );
                    ok = false;
                }
                None => {
                    d.at(
                        &s.span(),
                        format!(
                            "controller '{name}': no plant output named '{}'",
                            s.get_ref()
                        ),
                    );
                    ok = false;
                }
            }
        }
        let mut targets = Vec::new();
        for t in &c.actuators {
            if let Some(i) = actuators.iter().position(|x| &x.name == t.get_ref()) {
                targets.push(ControllerTarget::Actuator(i));
            } else if let Some(i) = plant.input(t.get_ref()) {
                targets.push(ControllerTarget::Input(i));
            } else {
                d.at(
                    &t.span(),
                    format!(
                        "controller '{name}': '{}' is neither an [[actuators]] name nor a plant input",
                        t.get_ref()
                    ),
                );
                ok = false;
            }
        }
        if c.sensors.is_empty() || c.actuators.is_empty() {
            d.at(
                &at,
                format!("controller '{name}': give at least one sensor and one actuator"),
            );
            ok = false;
        }
        if c.mat.is_some() && [&c.a, &c.b, &c.c, &c.d].iter().any(|x| x.is_some()) {
            d.at(
                &at,
                format!("controller '{name}': give either mat or a, b, c, d, not both"),
            );
            continue;
        }
        let mut got: [Option<Mat<f64>>; 4] = [None, None, None, None];
        let mut read_ok = true;
        let mat_file = c.mat.is_some();
        for (key, src) in controller_sources(c) {
            let idx = "ABCD".find(key).expect("a state-space key");
            // A .mat file without A, B and C is a static gain: read A only if the file has it.
            if mat_file && key != "D" {
                let path = base.join(src.get_ref().rsplit_once(':').map_or("", |x| x.0));
                if let Ok(vars) = rotorvib_io::read_mat(&path)
                    && !vars.iter().any(|v| v.name == key)
                {
                    continue;
                }
            }
            match read_real(
                base,
                &src,
                &format!("controller '{name}': {}", key.to_lowercase()),
                d,
            ) {
                Some(m) => got[idx] = Some(m),
                None => read_ok = false,
            }
        }
        if !read_ok || !ok {
            continue;
        }
        let (ns, na) = (sensors.len(), targets.len());
        let [a, b, cm, dm] = got;
        let system = match (a, b, cm) {
            (None, None, None) => match dm {
                Some(dm) => [Mat::zeros(0, 0), Mat::zeros(0, ns), Mat::zeros(na, 0), dm],
                None => {
                    d.at(
                        &at,
                        format!("controller '{name}': give a, b and c (and d), or d alone for a static gain"),
                    );
                    continue;
                }
            },
            (Some(a), Some(b), Some(cm)) => {
                let dm = dm.unwrap_or_else(|| Mat::zeros(na, ns));
                [a, b, cm, dm]
            }
            _ => {
                d.at(
                    &at,
                    format!("controller '{name}': give a, b and c together (or d alone for a static gain)"),
                );
                continue;
            }
        };
        let n = system[0].nrows();
        let shapes = [
            ("a", (n, n)),
            ("b", (n, ns)),
            ("c", (na, n)),
            ("d", (na, ns)),
        ];
        let mut shape_ok = true;
        for ((key, (r, k)), m) in shapes.iter().zip(&system) {
            if (m.nrows(), m.ncols()) != (*r, *k) {
                d.at(
                    &at,
                    format!(
                        "controller '{name}': {key} is {}x{}, expected {r}x{k} ({n} states, {ns} sensors, {na} actuators)",
                        m.nrows(),
                        m.ncols()
                    ),
                );
                shape_ok = false;
            }
        }
        if shape_ok {
            out.push(Controller {
                name: name.clone(),
                system,
                sensors,
                targets,
            });
        }
    }
    out
}
