//! `[plant.flight]`: a free structure's rigid-body modes replaced by a flight-mechanics block.

use crate::diag::Diagnostics;
use faer::Mat;
use rotorvib_ss::{Channel, Quantity, StateSpace};
use toml::Spanned;

/// A flight-mechanics subsystem from its derivative tables.
pub(crate) fn flight_block_of(
    name: &str,
    f: &Spanned<crate::schema::FlightSpec>,
    d: &mut Diagnostics,
) -> Option<StateSpace> {
    let model = flight_model_of(name, f, d)?;
    match rotorvib_ss::flight_block(&model) {
        Ok(ss) => Some(ss),
        Err(e) => {
            d.at(&f.span(), format!("subsystem '{name}': {e}"));
            None
        }
    }
}

/// The flight model of a `flight` table.
pub(crate) fn flight_model_of(
    name: &str,
    f: &Spanned<crate::schema::FlightSpec>,
    d: &mut Diagnostics,
) -> Option<rotorvib_ss::blocks::FlightModel> {
    use rotorvib_ss::blocks::{ControlDerivatives, FlightModel, Lateral, Longitudinal, Trim};
    let v = f.get_ref();
    let mut ok = true;
    let mut take = |t: &Spanned<toml::Table>, keys: &[&str], d: &mut Diagnostics| -> Vec<f64> {
        for k in t.get_ref().keys() {
            if !keys.contains(&k.as_str()) {
                d.at(
                    &t.span(),
                    format!(
                        "subsystem '{name}': unknown derivative '{k}' (one of {})",
                        keys.join(", ")
                    ),
                );
                ok = false;
            }
        }
        keys.iter()
            .map(|k| match t.get_ref().get(*k) {
                Some(toml::Value::Float(x)) => *x,
                Some(toml::Value::Integer(i)) => *i as f64,
                Some(_) => {
                    d.at(
                        &t.span(),
                        format!("subsystem '{name}': derivative '{k}' must be a number"),
                    );
                    ok = false;
                    0.0
                }
                None => {
                    d.at(
                        &t.span(),
                        format!("subsystem '{name}': derivative '{k}' is missing"),
                    );
                    ok = false;
                    0.0
                }
            })
            .collect()
    };
    let lon = take(
        &v.longitudinal,
        &[
            "x_u", "x_w", "x_q", "z_u", "z_w", "z_q", "m_u", "m_w", "m_q",
        ],
        d,
    );
    let lat = v.lateral.as_ref().map(|t| {
        take(
            t,
            &[
                "y_v", "y_p", "y_r", "l_v", "l_p", "l_r", "n_v", "n_p", "n_r",
            ],
            d,
        )
    });
    let mut controls = Vec::new();
    for c in &v.controls {
        let t = c.get_ref();
        let Some(toml::Value::String(ch)) = t.get("channel") else {
            d.at(
                &c.span(),
                format!("subsystem '{name}': a control needs channel = \"name\""),
            );
            ok = false;
            continue;
        };
        let num = |k: &str| match t.get(k) {
            Some(toml::Value::Float(x)) => *x,
            Some(toml::Value::Integer(i)) => *i as f64,
            _ => 0.0,
        };
        for k in t.keys() {
            if !["channel", "x", "y", "z", "l", "m", "n"].contains(&k.as_str()) {
                d.at(
                    &c.span(),
                    format!("subsystem '{name}': control '{ch}': unknown key '{k}'"),
                );
                ok = false;
            }
        }
        controls.push(ControlDerivatives {
            channel: Channel::new(ch.clone(), Quantity::Signal),
            x: num("x"),
            y: num("y"),
            z: num("z"),
            l: num("l"),
            m: num("m"),
            n: num("n"),
        });
    }
    if !ok {
        return None;
    }
    let model = FlightModel {
        name: name.to_string(),
        trim: Trim {
            u0_m_s: *v.u0_m_s.get_ref(),
            w0_m_s: v.w0_m_s.as_ref().map_or(0.0, |x| *x.get_ref()),
            theta0_rad: v.theta0_rad.as_ref().map_or(0.0, |x| *x.get_ref()),
            gravity_m_s2: v.gravity_m_s2.as_ref().map_or(9.80665, |x| *x.get_ref()),
        },
        longitudinal: Longitudinal {
            x_u: lon[0],
            x_w: lon[1],
            x_q: lon[2],
            z_u: lon[3],
            z_w: lon[4],
            z_q: lon[5],
            m_u: lon[6],
            m_w: lon[7],
            m_q: lon[8],
        },
        lateral: lat.map(|l| Lateral {
            y_v: l[0],
            y_p: l[1],
            y_r: l[2],
            l_v: l[3],
            l_p: l[4],
            l_r: l[5],
            n_v: l[6],
            n_p: l[7],
            n_r: l[8],
        }),
        controls,
    };
    Some(model)
}

/// `[plant.flight]`: the flight block on the rigid-body modal coordinates of the exported modal
/// plant. The rigid mode shapes at the reference point give, mass-normalised, the rigid mass
/// matrix there (M = Ψ⁻ᵀΨ⁻¹) and from its coupling block the CG (M_θt = m[c×], c = CG − point).
pub(crate) fn flight_substitution(
    mm: &rotorvib_cms::ModalModel,
    f: &Spanned<crate::schema::StructureFlightSpec>,
    rigid_rad_s: f64,
    d: &mut Diagnostics,
) -> Option<rotorvib_ss::Substituted> {
    use rotorvib_ss::{RigidModeMap, RigidSubstitution};
    let s = f.get_ref();
    let ss = &mm.state_space;
    let rigid: Vec<usize> = (0..mm.rigid.len()).filter(|&i| mm.rigid[i]).collect();
    if rigid.len() != 6 {
        d.at(
            &f.span(),
            format!(
                "plant.flight: the structure has {} rigid-body modes; a flight block replaces exactly 6 (a free-free structure)",
                rigid.len()
            ),
        );
        return None;
    }
    let names = s.reference_outputs.get_ref();
    let want = [
        Quantity::Displacement,
        Quantity::Displacement,
        Quantity::Displacement,
        Quantity::Rotation,
        Quantity::Rotation,
        Quantity::Rotation,
    ];
    let mut rows = Vec::new();
    for (k, n) in names.iter().enumerate() {
        match ss.outputs().iter().position(|c| c.name == *n) {
            Some(o) if k < 6 && ss.outputs()[o].quantity == want[k] => rows.push(o),
            _ => {
                d.at(
                    &s.reference_outputs.span(),
                    format!(
                        "plant.flight.reference_outputs: give the displacements x, y, z and rotations x, y, z of one point; '{n}' is not the {}",
                        if k < 6 { want[k].to_string() } else { "one too many".into() }
                    ),
                );
                return None;
            }
        }
    }
    if rows.len() != 6 {
        d.at(
            &s.reference_outputs.span(),
            format!(
                "plant.flight.reference_outputs: give 6 outputs, got {}",
                rows.len()
            ),
        );
        return None;
    }
    let psi_node = Mat::<f64>::from_fn(6, 6, |i, j| mm.output_weights[(rows[i], rigid[j])]);
    // M at the point, structural axes: Ψ⁻ᵀ Ψ⁻¹ (the rigid modes are mass-normalised).
    let Some(inv) = inverse_of(&psi_node) else {
        d.at(&s.reference_outputs.span(), "plant.flight.reference_outputs: the rigid-body mode shapes at this point are singular (the six outputs do not span the rigid motions)");
        return None;
    };
    let m_node = inv.transpose() * &inv;
    let mass = m_node[(0, 0)];
    let c = [
        m_node[(5, 1)] / mass,
        m_node[(3, 2)] / mass,
        m_node[(4, 0)] / mass,
    ];
    let node_minus_cg = [-c[0], -c[1], -c[2]];
    let r = s
        .structure_to_body
        .as_ref()
        .map_or([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -1.0]], |v| {
            *v.get_ref()
        });
    let err = |e: String, d: &mut Diagnostics| d.at(&f.span(), format!("plant.flight: {e}"));
    let psi_cg = match RigidModeMap::shapes_at_cg(&psi_node, node_minus_cg, r) {
        Ok(p) => p,
        Err(e) => {
            err(e.to_string(), d);
            return None;
        }
    };
    // The rigid mass matrix at the CG in body axes, from the same mass-normalised shapes.
    let Some(inv_cg) = inverse_of(&psi_cg) else {
        err("the rigid-body shapes at the CG are singular".into(), d);
        return None;
    };
    let m_cg = inv_cg.transpose() * &inv_cg;
    let map = match RigidModeMap::from_shapes_at_cg(psi_cg, &m_cg) {
        Ok(m) => m,
        Err(e) => {
            err(e.to_string(), d);
            return None;
        }
    };
    let model = flight_model_of("flight", &s.derivatives, d)?;
    // ∂y/∂η̈_r: the export's modal weights on the rigid modes, for the acceleration outputs.
    let accel = Mat::<f64>::from_fn(ss.n_outputs(), 6, |o, j| match ss.outputs()[o].quantity {
        Quantity::Acceleration | Quantity::AngularAcceleration => mm.output_weights[(o, rigid[j])],
        _ => 0.0,
    });
    match rotorvib_ss::substitute_rigid_body(
        ss,
        &RigidSubstitution {
            flight: model,
            map,
            rigid_threshold_rad_s: rigid_rad_s,
            rigid_accel_rows: accel,
        },
    ) {
        Ok(sub) => Some(sub),
        Err(e) => {
            err(e.to_string(), d);
            None
        }
    }
}

/// The inverse of a small matrix, `None` when it is singular to working accuracy
/// (‖A A⁻¹ − I‖ > 1e-8).
pub(crate) fn inverse_of(a: &Mat<f64>) -> Option<Mat<f64>> {
    let n = a.nrows();
    let inv = faer::linalg::solvers::DenseSolveCore::inverse(&a.full_piv_lu());
    let r = a * &inv;
    let ok = (0..n).all(|i| {
        (0..n).all(|j| {
            let e = r[(i, j)] - if i == j { 1.0 } else { 0.0 };
            e.is_finite() && e.abs() <= 1e-8
        })
    });
    ok.then_some(inv)
}
