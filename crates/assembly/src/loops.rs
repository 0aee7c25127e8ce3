//! Closing device loops on the nominal plant: in the frequency domain for responses, in state
//! space (from the devices' realizations) for closed-loop poles.
//!
//! Every frequency-domain closure goes through [`close_loop`], which hands the plant blocks and
//! the devices to rotorvib-ss's loop-closure kernel: devices see terminal displacements
//! (rotations), the kernel converting a velocity or acceleration terminal exactly and refusing an
//! ill-posed loop. Several devices may share a plant channel (a DAVI and an occupant on
//! the same seat): the loop uses each channel once and adds the devices' contributions.

use crate::model::Model;
use faer::MatRef;
use faer::{Mat, c64};
use rotorvib_devices::Device;
use rotorvib_ss::{
    ClosureScratch, FeedbackSign, FrequencyResponse, LoopBlocks, LoopCache, Quantity, SsError,
    StateSpace, feedback,
};
use thiserror::Error;

/// A loop that cannot be closed.
#[derive(Debug, Error)]
pub enum LoopError {
    /// The plant failed (a frequency on a pole, an ill-posed loop).
    #[error(transparent)]
    Plant(#[from] SsError),
    /// A device failed at this frequency.
    #[error("device '{device}': {reason}")]
    Device {
        /// The device.
        device: String,
        /// Why.
        reason: String,
    },
    /// The closed-loop state space cannot be formed.
    #[error("closed-loop realization: {0}")]
    Realization(String),
}

/// The loop channels of a configuration: unique plant outputs and inputs the devices use, and
/// each device's terminals as positions in them.
#[derive(Debug, Clone)]
pub struct Layout {
    /// Plant outputs measuring device terminal motion (unique).
    pub y_outputs: Vec<usize>,
    /// Plant inputs carrying device forces (unique).
    pub u_inputs: Vec<usize>,
    /// Per device (index into the model's devices): terminal positions in `y_outputs` and `u_inputs`.
    pub terminals: Vec<(usize, Vec<usize>, Vec<usize>)>,
}

impl Layout {
    /// The layout of the devices `members` (indices into `model.devices`).
    pub fn new(model: &Model, members: &[usize]) -> Layout {
        let mut y = Vec::new();
        let mut u = Vec::new();
        let mut terms = Vec::new();
        for &di in members {
            let mut ty = Vec::new();
            let mut tu = Vec::new();
            for &(o, i) in &model.devices[di].recipe.ties {
                let py = y.iter().position(|&x| x == o).unwrap_or_else(|| {
                    y.push(o);
                    y.len() - 1
                });
                let pu = u.iter().position(|&x| x == i).unwrap_or_else(|| {
                    u.push(i);
                    u.len() - 1
                });
                ty.push(py);
                tu.push(pu);
            }
            terms.push((di, ty, tu));
        }
        Layout {
            y_outputs: y,
            u_inputs: u,
            terminals: terms,
        }
    }
}

/// Per load case, `z` (performance outputs) and `y` (terminal displacements or rotations).
pub type CaseResponses = (Vec<Vec<c64>>, Vec<Vec<c64>>);

/// The closed loop of the devices `devices` on one frequency's plant blocks, for the load
/// vectors in the columns of `loads` (nw × nc): rotorvib-ss's loop-closure kernel
/// ([`LoopCache`]) converts each terminal channel from the quantity its plant output measures to
/// displacement (rotation), refuses an ill-posed `I + G_yu K`, and returns per case
/// `z = G_zw w − G_zu K y` and `y` in displacement (rotation).
///
/// # Errors
/// [`LoopError::Device`] when a device cannot be evaluated at ω; [`LoopError::Plant`] for an
/// ill-posed loop or a terminal that is not a motion.
pub fn close_loop(
    model: &Model,
    layout: &Layout,
    blocks: &LoopBlocks,
    devices: &[(usize, &dyn Device)],
    loads: MatRef<'_, c64>,
    omega_rad_s: f64,
) -> Result<CaseResponses, LoopError> {
    let terminals: Vec<Quantity> = layout
        .y_outputs
        .iter()
        .map(|&o| model.plant.outputs()[o].quantity)
        .collect();
    let cache = LoopCache::new(blocks, &terminals, loads, omega_rad_s)?;
    let mut scratch = ClosureScratch::for_cache(&cache);
    let kds: Vec<Mat<c64>> = layout
        .terminals
        .iter()
        .map(|(di, _, _)| {
            let dev = devices
                .iter()
                .find(|(i, _)| i == di)
                .map(|(_, d)| *d)
                .expect("every device of the layout is built");
            dev.dynamic_stiffness(omega_rad_s)
                .map_err(|e| LoopError::Device {
                    device: model.devices[*di].recipe.name.clone(),
                    reason: e.to_string(),
                })
        })
        .collect::<Result<_, _>>()?;
    let mut closing = cache.begin(&mut scratch);
    for ((_, ty, tu), kd) in layout.terminals.iter().zip(&kds) {
        closing.add_device(kd.as_ref(), ty, tu)?;
    }
    let view = closing.finish()?;
    let nc = loads.ncols();
    Ok((
        (0..nc).map(|c| view.z(c).to_vec()).collect(),
        (0..nc).map(|c| view.y(c).to_vec()).collect(),
    ))
}

/// A configuration's loop on the plant: the plant's frequency response restricted once to
/// `[z; y] × [all inputs; u]`, evaluated at any ω.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    sub: FrequencyResponse,
    nz: usize,
    m: usize,
    /// The loop channels.
    pub layout: Layout,
}

impl ClosedLoop {
    /// Prepares the loop of `members` with performance outputs `z_outputs`.
    ///
    /// # Errors
    /// [`LoopError::Plant`] for an index out of range (a programming error upstream).
    pub fn new(
        model: &Model,
        frf: &FrequencyResponse,
        members: &[usize],
        z_outputs: &[usize],
    ) -> Result<Self, LoopError> {
        let layout = Layout::new(model, members);
        let m = model.plant.n_inputs();
        let outputs: Vec<usize> = z_outputs.iter().chain(&layout.y_outputs).copied().collect();
        let inputs: Vec<usize> = (0..m).chain(layout.u_inputs.iter().copied()).collect();
        Ok(ClosedLoop {
            sub: frf.restrict(&outputs, &inputs)?,
            nz: z_outputs.len(),
            m,
            layout,
        })
    }

    /// `(z, y)` for the load vector `w` (all plant inputs) at ω with `devices` closed on the
    /// plant: z at the performance outputs, y the measured loop channels.
    ///
    /// # Errors
    /// [`LoopError`] for a pole on the axis, an ill-posed loop or a device failure.
    pub fn response(
        &self,
        model: &Model,
        devices: &[(usize, &dyn Device)],
        w: &[c64],
        omega_rad_s: f64,
    ) -> Result<(Vec<c64>, Vec<c64>), LoopError> {
        let g = self.sub.eval(omega_rad_s)?;
        let blocks = LoopBlocks::split(g.as_ref(), self.nz, self.m);
        let loads = MatRef::from_column_major_slice(w, w.len(), 1);
        let (mut z, mut y) = close_loop(model, &self.layout, &blocks, devices, loads, omega_rad_s)?;
        Ok((z.swap_remove(0), y.swap_remove(0)))
    }

    /// [`ClosedLoop::response`] for several load vectors at one ω: the plant is evaluated once.
    ///
    /// # Errors
    /// As [`ClosedLoop::response`].
    pub fn responses(
        &self,
        model: &Model,
        devices: &[(usize, &dyn Device)],
        ws: &[Vec<c64>],
        omega_rad_s: f64,
    ) -> Result<Vec<Vec<c64>>, LoopError> {
        let g = self.sub.eval(omega_rad_s)?;
        let blocks = LoopBlocks::split(g.as_ref(), self.nz, self.m);
        let m = ws.first().map_or(self.m, Vec::len);
        let loads = Mat::from_fn(m, ws.len(), |i, c| ws[c][i]);
        let (z, _) = close_loop(
            model,
            &self.layout,
            &blocks,
            devices,
            loads.as_ref(),
            omega_rad_s,
        )?;
        Ok(z)
    }

    /// Terminal displacements (rotations) of device `di` from the loop's terminal vector `y` of
    /// [`ClosedLoop::response`] (already in displacement).
    pub fn terminal_displacements(&self, di: usize, y: &[c64]) -> Vec<c64> {
        let (_, ty, _) = self
            .layout
            .terminals
            .iter()
            .find(|(i, _, _)| *i == di)
            .expect("the device is in the loop");
        ty.iter().map(|&p| y[p]).collect()
    }
}

/// Rows giving a terminal channel's displacement, velocity and acceleration in terms of the plant
/// state (augmented with integrators where the channel measures a derivative).
struct Kinematics {
    /// Rows over `[x; ξ]` and feedthrough rows over the plant inputs: d, v, a.
    c: [Vec<f64>; 3],
    d: [Vec<f64>; 3],
}

/// The closed-loop poles of the plant with the devices `devices` attached, from their
/// realizations. A device with a structural loss factor uses its equivalent viscous damping at
/// `omega_rad_s` (reported by the returned flag).
///
/// A terminal channel measuring acceleration gets two integrator states (velocity and
/// displacement), one measuring velocity one; these add poles at exactly 0 (the constants of
/// integration), which the verdict counts with the rigid-body poles.
///
/// # Errors
/// [`LoopError::Realization`] when a device has no realization or a displacement channel has a
/// direct feedthrough; [`LoopError::Plant`] for an ill-posed loop.
pub fn closed_loop_poles(
    model: &Model,
    layout: &Layout,
    devices: &[(usize, &dyn Device)],
    omega_rad_s: f64,
) -> Result<(Vec<c64>, bool), LoopError> {
    let (cl, equivalent) = if layout.y_outputs.is_empty() {
        (model.plant.clone(), false)
    } else {
        closed_loop_system(model, layout, devices, omega_rad_s)?
    };
    Ok((without_flight_poles(model, &cl)?, equivalent))
}

/// The poles of `cl` (whose first states are the plant's) without the flight poles of the
/// model's flight-mechanics subsystems: those are classified by their eigenvectors'
/// participation in the flight states ([`flight_poles`]) and reported apart.
fn without_flight_poles(model: &Model, cl: &StateSpace) -> Result<Vec<c64>, LoopError> {
    let all = rotorvib_ss::poles(cl)?;
    if model.flight_states.is_empty() {
        return Ok(all);
    }
    let flight = flight_poles(model, cl)?;
    let mut out = Vec::with_capacity(all.len());
    let mut used = vec![false; flight.len()];
    for p in all {
        let tol = 1e-8 * p.norm().max(1.0);
        if let Some(k) = (0..flight.len()).find(|&k| !used[k] && (flight[k] - p).norm() <= tol) {
            used[k] = true;
        } else {
            out.push(p);
        }
    }
    Ok(out)
}

/// The flight poles of `cl` (first states the plant's): poles whose right eigenvector lies mostly
/// in the states of a flight-mechanics subsystem.
///
/// # Errors
/// [`LoopError::Realization`] if the classification's eigensolver fails.
pub fn flight_poles(model: &Model, cl: &StateSpace) -> Result<Vec<c64>, LoopError> {
    let mut out = Vec::new();
    for r in &model.flight_states {
        let rep =
            rotorvib_ss::classify_flight_poles(cl, r.clone(), model.rigid_body_threshold_rad_s)
                .map_err(|e| LoopError::Realization(format!("flight-pole classification: {e}")))?;
        out.extend(rep.flight.iter().map(|p| p.value));
    }
    Ok(out)
}

/// The closed loop of [`closed_loop_poles`] as a state-space system: inputs the plant's inputs
/// (external forces), outputs the displacement, velocity and acceleration of every loop channel
/// of `layout` (channel-major: d₁ v₁ a₁ d₂ …); states the plant's, the integrators of derivative
/// channels, then the devices'. Devices of `layout` missing from `devices` (a periodic device
/// closed elsewhere) contribute nothing: their channels are only measured.
///
/// # Errors
/// As [`closed_loop_poles`].
pub fn closed_loop_system(
    model: &Model,
    layout: &Layout,
    devices: &[(usize, &dyn Device)],
    omega_rad_s: f64,
) -> Result<(StateSpace, bool), LoopError> {
    let plant = &model.plant;
    let (n, m) = (plant.n_states(), plant.n_inputs());
    // Augmented states: one or two integrators per derivative channel.
    let mut extra = 0usize;
    let mut plans = Vec::new();
    for &o in &layout.y_outputs {
        let k = match plant.outputs()[o].quantity {
            Quantity::Velocity | Quantity::AngularVelocity => 1,
            Quantity::Acceleration | Quantity::AngularAcceleration => 2,
            _ => 0,
        };
        plans.push((o, k, n + extra));
        extra += k;
    }
    let na = n + extra;
    let a = plant.a();
    let b = plant.b();
    let row = |o: usize| -> Vec<f64> { (0..n).map(|j| plant.c()[(o, j)]).collect() };
    let drow = |o: usize| -> Vec<f64> { (0..m).map(|j| plant.d()[(o, j)]).collect() };
    let times_a = |r: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|j| (0..n).map(|l| r[l] * a[(l, j)]).sum())
            .collect()
    };
    let times_b = |r: &[f64]| -> Vec<f64> {
        (0..m)
            .map(|j| (0..n).map(|l| r[l] * b[(l, j)]).sum())
            .collect()
    };
    let pad = |r: Vec<f64>| -> Vec<f64> {
        let mut v = r;
        v.resize(na, 0.0);
        v
    };
    let unit = |at: usize| -> Vec<f64> {
        let mut v = vec![0.0; na];
        v[at] = 1.0;
        v
    };
    let zero_m = vec![0.0; m];
    let mut kin = Vec::new();
    let mut aa = Mat::<f64>::zeros(na, na);
    let mut ba = Mat::<f64>::zeros(na, m);
    for i in 0..n {
        for j in 0..n {
            aa[(i, j)] = a[(i, j)];
        }
        for j in 0..m {
            ba[(i, j)] = b[(i, j)];
        }
    }
    let scale = |v: &[f64]| v.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    for &(o, k, at) in &plans {
        let c0 = row(o);
        let d0 = drow(o);
        let name = &plant.outputs()[o].name;
        let entry = match k {
            0 => {
                if scale(&d0) > 0.0 {
                    return Err(LoopError::Realization(format!(
                        "displacement channel '{name}' has a direct feedthrough"
                    )));
                }
                let ca = times_a(&c0);
                let cb = times_b(&c0);
                if scale(&cb) > 1e-12 * scale(&times_b(&ca)).max(1e-300) {
                    return Err(LoopError::Realization(format!(
                        "the velocity of displacement channel '{name}' responds instantly to the inputs; give a velocity or acceleration channel instead"
                    )));
                }
                Kinematics {
                    c: [pad(c0.clone()), pad(ca.clone()), pad(times_a(&ca))],
                    d: [zero_m.clone(), zero_m.clone(), times_b(&ca)],
                }
            }
            1 => {
                if scale(&d0) > 0.0 {
                    return Err(LoopError::Realization(format!(
                        "velocity channel '{name}' has a direct feedthrough"
                    )));
                }
                // ξ̇ = v.
                for j in 0..n {
                    aa[(at, j)] = c0[j];
                }
                Kinematics {
                    c: [unit(at), pad(c0.clone()), pad(times_a(&c0))],
                    d: [zero_m.clone(), zero_m.clone(), times_b(&c0)],
                }
            }
            _ => {
                // ξ̇_v = a = c x + d u, ξ̇_d = ξ_v.
                for j in 0..n {
                    aa[(at, j)] = c0[j];
                }
                for j in 0..m {
                    ba[(at, j)] = d0[j];
                }
                aa[(at + 1, at)] = 1.0;
                Kinematics {
                    c: [unit(at + 1), unit(at), pad(c0.clone())],
                    d: [zero_m.clone(), zero_m.clone(), d0.clone()],
                }
            }
        };
        kin.push(entry);
    }
    // The augmented plant: outputs d, v, a of every loop channel (channel-major: d₁ v₁ a₁ d₂ …).
    let ny = layout.y_outputs.len();
    let ca = Mat::<f64>::from_fn(3 * ny, na, |r, j| kin[r / 3].c[r % 3][j]);
    let da = Mat::<f64>::from_fn(3 * ny, m, |r, j| kin[r / 3].d[r % 3][j]);
    let p_aug = StateSpace::unnamed(aa, ba, ca, da)?;
    // The devices as one state-space block: inputs the augmented outputs, outputs the plant inputs.
    let mut equivalent = false;
    let mut blocks = Vec::new();
    for (di, ty, tu) in &layout.terminals {
        let Some(dev) = devices.iter().find(|(i, _)| i == di).map(|(_, d)| *d) else {
            continue;
        };
        let r = match dev.realization() {
            Ok(r) => r,
            Err(_) => {
                equivalent = true;
                dev.realization_at(omega_rad_s).map_err(|e| {
                    LoopError::Realization(format!(
                        "device '{}': {e}",
                        model.devices[*di].recipe.name
                    ))
                })?
            }
        };
        let ss = r.state_space().map_err(|e| {
            LoopError::Realization(format!("device '{}': {e}", model.devices[*di].recipe.name))
        })?;
        blocks.push((ss, ty.clone(), tu.clone()));
    }
    let nd: usize = blocks.iter().map(|(s, _, _)| s.n_states()).sum();
    let mut a_d = Mat::<f64>::zeros(nd, nd);
    let mut b_d = Mat::<f64>::zeros(nd, 3 * ny);
    let mut c_d = Mat::<f64>::zeros(m, nd);
    let mut d_d = Mat::<f64>::zeros(m, 3 * ny);
    let mut off = 0;
    for (ss, ty, tu) in &blocks {
        let (ns, nt) = (ss.n_states(), ty.len());
        // Device inputs: [y (nt), ẏ (nt), ÿ (nt)] → augmented output rows 3·ty + {0, 1, 2}.
        let col_of = |k: usize| 3 * ty[k % nt] + k / nt;
        for i in 0..ns {
            for j in 0..ns {
                a_d[(off + i, off + j)] = ss.a()[(i, j)];
            }
            for k in 0..3 * nt {
                b_d[(off + i, col_of(k))] += ss.b()[(i, k)];
            }
        }
        for (t, &pu) in tu.iter().enumerate() {
            let plant_in = layout.u_inputs[pu];
            for j in 0..ns {
                c_d[(plant_in, off + j)] += ss.c()[(t, j)];
            }
            for k in 0..3 * nt {
                d_d[(plant_in, col_of(k))] += ss.d()[(t, k)];
            }
        }
        off += ns;
    }
    let dev_ss = StateSpace::unnamed(a_d, b_d, c_d, d_d)?;
    // u = w − f_A: negative feedback of the devices on the augmented plant.
    let cl = feedback(&p_aug, &dev_ss, FeedbackSign::Negative)?;
    Ok((cl, equivalent))
}
