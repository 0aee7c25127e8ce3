//! The performance sensors as linear functions of the plant outputs a loop measures.
//!
//! A sensor is a plant output (`ckpt1.az`) or the acceleration of a fixture's internal DOF (an
//! occupant's body part, `pilot.head.az`). The latter is no plant output: it follows from the
//! fixture's terminal motion, which is. With x_i = −D_ii⁻¹ D_it y the internal motion of a
//! network device for terminal displacements y (docs/theory.md), the part's acceleration is
//!
//! ```text
//! a_part(ω) = −ω² Σ_j X_part,j(ω) c_j(ω) z_j,   X_part,j = x_part for y = e_j,
//! ```
//!
//! with z_j the closed-loop phasor of the plant output the device's terminal j measures and
//! c_j = 1/(jω)^k its conversion to displacement (k = 0, 1, 2 for a displacement, velocity or
//! acceleration channel). The sensors are therefore s = L(ω) z over the measured rows, L an
//! nsensors × nrows matrix: every analysis closes its loop on [`SensorMap::rows`] as before and
//! maps the result, and the T matrix of harmonic control and the tuning's cached blocks map the
//! same way (L G_zw, L G_zu). A fixture is in every configuration with fixed parameters, so L is
//! the same for the baseline and every device set: J₀ and J weigh the same body parts.
//!
//! Without internal sensors the rows are the sensors' own outputs, in order, and L = I: the map
//! copies and changes no digit.

use crate::model::{Analysis, Model, SensorChannel};
use crate::run::RunError;
use faer::{Mat, c64};
use rotorvib_devices::Device;

/// One sensor's source among the measured rows.
#[derive(Debug, Clone)]
enum Tap {
    /// The value of row `k`.
    Row(usize),
    /// Internal output `part` of device `device`, from the rows of its terminals (in order).
    Internal {
        device: usize,
        part: usize,
        terminals: Vec<usize>,
    },
}

/// The measured rows of a loop's performance outputs and the map from them to the sensors.
#[derive(Debug, Clone)]
pub(crate) struct SensorMap {
    rows: Vec<usize>,
    taps: Vec<Tap>,
}

impl SensorMap {
    /// The map of the model's sensors: plant sensors first take their own rows (sensor order),
    /// then each terminal output a body-part sensor needs is appended once.
    pub(crate) fn new(model: &Model) -> Self {
        let mut rows: Vec<usize> = model
            .sensors
            .iter()
            .filter_map(crate::model::Sensor::plant_output)
            .collect();
        let mut taps = Vec::with_capacity(model.sensors.len());
        let mut plant_k = 0;
        for s in &model.sensors {
            match s.channel {
                SensorChannel::Plant(_) => {
                    taps.push(Tap::Row(plant_k));
                    plant_k += 1;
                }
                SensorChannel::Internal { device, part } => {
                    let terminals = model.devices[device]
                        .recipe
                        .ties
                        .iter()
                        .map(|&(o, _)| match rows.iter().position(|&r| r == o) {
                            Some(k) => k,
                            None => {
                                rows.push(o);
                                rows.len() - 1
                            }
                        })
                        .collect();
                    taps.push(Tap::Internal {
                        device,
                        part,
                        terminals,
                    });
                }
            }
        }
        SensorMap { rows, taps }
    }

    /// The plant outputs a loop measures for the sensors.
    pub(crate) fn rows(&self) -> &[usize] {
        &self.rows
    }

    /// Whether every sensor is a plant output (L = I).
    pub(crate) fn is_identity(&self) -> bool {
        self.taps.iter().all(|t| matches!(t, Tap::Row(_)))
    }

    /// Coefficients of an internal sensor over its terminal rows at ω.
    fn coefficients(
        &self,
        model: &Model,
        a: &Analysis,
        device: &dyn Device,
        (di, part): (usize, usize),
        omega_rad_s: f64,
    ) -> Result<Vec<c64>, RunError> {
        let ties = &model.devices[di].recipe.ties;
        let nt = ties.len();
        let name = || model.devices[di].recipe.name.clone();
        let mut out = Vec::with_capacity(nt);
        for (j, &(o, _)) in ties.iter().enumerate() {
            let mut e = vec![c64::new(0.0, 0.0); nt];
            e[j] = c64::new(1.0, 0.0);
            let x = device
                .internal_motion(omega_rad_s, &e)
                .map_err(|source| RunError::Device {
                    analysis: a.name.clone(),
                    device: name(),
                    what: "internal motion",
                    source: Box::new(source),
                })?;
            let conv =
                rotorvib_ss::to_displacement_like(model.plant.outputs()[o].quantity, omega_rad_s)
                    .map_err(|e| RunError::Device {
                    analysis: a.name.clone(),
                    device: name(),
                    what: "terminal motion",
                    source: Box::new(rotorvib_devices::DeviceError::StateSpace(e)),
                })?;
            out.push(x[part] * conv * (-omega_rad_s * omega_rad_s));
        }
        Ok(out)
    }

    /// L(ω): nsensors × nrows, the sensors' phasors per unit phasor of each measured row.
    /// `device(i)` is the built device `i` of the model (a fixture for internal sensors).
    pub(crate) fn matrix<'d>(
        &self,
        model: &Model,
        a: &Analysis,
        device: impl Fn(usize) -> &'d dyn Device,
        omega_rad_s: f64,
    ) -> Result<Mat<c64>, RunError> {
        let mut l = Mat::<c64>::zeros(self.taps.len(), self.rows.len());
        for (i, t) in self.taps.iter().enumerate() {
            match t {
                Tap::Row(k) => l[(i, *k)] = c64::new(1.0, 0.0),
                Tap::Internal {
                    device: di,
                    part,
                    terminals,
                } => {
                    let c = self.coefficients(model, a, device(*di), (*di, *part), omega_rad_s)?;
                    for (&k, cj) in terminals.iter().zip(c) {
                        l[(i, k)] += cj;
                    }
                }
            }
        }
        Ok(l)
    }

    /// The sensors' phasors from the measured rows' phasors `z_rows` (at least
    /// [`SensorMap::rows`] long; rows beyond are ignored) at ω.
    pub(crate) fn phasors<'d>(
        &self,
        model: &Model,
        a: &Analysis,
        device: impl Fn(usize) -> &'d dyn Device,
        omega_rad_s: f64,
        z_rows: &[c64],
    ) -> Result<Vec<c64>, RunError> {
        let mut out = Vec::with_capacity(self.taps.len());
        for t in &self.taps {
            out.push(match t {
                Tap::Row(k) => z_rows[*k],
                Tap::Internal {
                    device: di,
                    part,
                    terminals,
                } => {
                    let c = self.coefficients(model, a, device(*di), (*di, *part), omega_rad_s)?;
                    terminals.iter().zip(c).map(|(&k, cj)| cj * z_rows[k]).sum()
                }
            });
        }
        Ok(out)
    }
}
