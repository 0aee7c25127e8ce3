//! `kind = "family"`: a plant over a parameter grid.

use super::*;
use crate::diag::Diagnostics;
use crate::schema::PlantSpec;
use std::path::Path;

/// `kind = "family"`: one plant per grid value of a parameter (`rotorvib_assembly::family`).
pub(crate) fn build_family_plant(
    p: &PlantSpec,
    whole: &std::ops::Range<usize>,
    base: &Path,
    rotor: Option<Rotor>,
    d: &mut Diagnostics,
    built: &mut BuiltPlant,
) {
    use crate::family::{FamilyOptions, Interpolation, PlantFamily};
    let (Some(param), Some(grid), Some(points)) = (&p.parameter, &p.grid, &p.points) else {
        d.at(
            whole,
            "a family plant needs parameter = \"name\", grid = [values] and one [[plant.points]] per grid value",
        );
        return;
    };
    let g = grid.get_ref().clone();
    if g.len() != points.len() {
        d.at(
            &grid.span(),
            format!(
                "plant.grid has {} values but {} [[plant.points]] are given",
                g.len(),
                points.len()
            ),
        );
        return;
    }
    built.family_eval.method = choice(
        p.interpolation.as_ref(),
        "plant.interpolation",
        &[
            ("cubic", Interpolation::Cubic),
            ("linear", Interpolation::Linear),
        ],
        d,
    )
    .unwrap_or(Interpolation::Cubic);
    let mut plants = Vec::new();
    let mut first: Option<BuiltPlant> = None;
    for pt in points {
        let inner = pt.get_ref();
        if matches!(inner.kind.get_ref().as_str(), "family") {
            d.at(&inner.kind.span(), "a family's point cannot be a family");
            return;
        }
        let b = build_plant(inner, &pt.span(), base, rotor, d);
        match &b.plant {
            Some(ss) => plants.push(ss.clone()),
            None => return,
        }
        if first.is_none() {
            first = Some(b);
        }
    }
    let first = first.expect("at least one point");
    let mut frf = rotorvib_ss::FrfOptions::auto();
    frf.rigid_body_threshold_rad_s = first.rigid_rad_s;
    let opts = FamilyOptions {
        frf,
        light_damping_max: 0.2,
        min_basis_cosine: 0.9,
    };
    let family = match PlantFamily::new(param.get_ref(), g.clone(), plants, &opts) {
        Ok(f) => f,
        Err(e) => {
            d.at(whole, format!("plant (family): {e}"));
            return;
        }
    };
    let value = p.value.as_ref().map_or(g[0], |v| *v.get_ref());
    let at = g.iter().position(|x| *x == value);
    let plant = match at {
        Some(k) => family.plants()[k].clone(),
        None => match family.state_space(value, &built.family_eval) {
            Ok(i) => {
                built
                    .warnings
                    .extend(i.warnings.iter().map(|w| w.to_string()));
                i.value
            }
            Err(e) => {
                let span = p.value.as_ref().map_or(whole.clone(), |v| v.span());
                d.at(
                    &span,
                    format!("plant.value {value}: {e} (choose a grid value, or plants with a consistent state basis)"),
                );
                return;
            }
        },
    };
    built
        .warnings
        .extend(family.mode_warnings().iter().map(|w| w.to_string()));
    built.channels = first.channels;
    built.axes = first.axes;
    built.rigid_rad_s = first.rigid_rad_s;
    built.plant = Some(plant);
    built.family = Some(family);
}
