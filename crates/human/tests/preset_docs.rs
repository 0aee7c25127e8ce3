//! The preset tables of docs/devices.md are generated from the registry
//! (`rotorvib_human::all_presets`); this test fails when the two disagree. After changing a
//! preset, regenerate the section with `ROTORVIB_BLESS_DOCS=1 cargo test --release -p
//! rotorvib-human --test preset_docs` and commit the docs with the reason.

use rotorvib_devices::{Bounds, Presence, PresetDescriptor};
use std::path::PathBuf;

const BEGIN: &str = "<!-- preset tables: generated from the registry, do not edit by hand -->";
const END: &str = "<!-- end of preset tables -->";

fn range(b: &Bounds) -> String {
    let num = |v: f64| {
        if v == f64::INFINITY {
            "∞".to_string()
        } else if v == f64::NEG_INFINITY {
            "−∞".to_string()
        } else {
            format!("{v}")
        }
    };
    let open_low = b.lower_open || b.min == f64::NEG_INFINITY;
    let open_high = b.max == f64::INFINITY;
    format!(
        "{}{}, {}{}",
        if open_low { "(" } else { "[" },
        num(b.min),
        num(b.max),
        if open_high { ")" } else { "]" }
    )
}

fn presence(p: Presence) -> String {
    match p {
        Presence::Required => "required".into(),
        Presence::Default(v) => format!("default {v}"),
        Presence::EitherOr(other) => format!("or `{other}`"),
    }
}

fn section(list: &[PresetDescriptor]) -> String {
    let mut s = String::new();
    s.push_str(BEGIN);
    s.push('\n');
    for d in list {
        s.push_str(&format!("\n### `{}` ({})\n\n", d.name, d.role.name()));
        s.push_str(&format!("{}.", d.summary));
        if d.periodic {
            s.push_str(" Periodic: harmonic analyses only.");
        }
        if d.terminals.is_empty() {
            s.push_str(" Terminals: named in the scenario.");
        } else {
            let t: Vec<String> = d.terminals.iter().map(|t| format!("`{t}`")).collect();
            s.push_str(&format!(" Terminals: {}.", t.join(", ")));
        }
        s.push('\n');
        if d.parameters.is_empty() {
            s.push_str("\nNo parameters.\n");
            continue;
        }
        s.push_str("\n| parameter | unit | range | given | tunable | meaning |\n");
        s.push_str("|---|---|---|---|---|---|\n");
        for p in d.parameters {
            s.push_str(&format!(
                "| `{}` | {} | {} | {} | {} | {} |\n",
                p.name,
                p.unit,
                range(&p.bounds),
                presence(p.presence),
                if p.tunable { "yes" } else { "no" },
                p.meaning
            ));
        }
        if d.open_parameters {
            s.push_str(
                "\nThe elements' own properties are parameters too, named by the network.\n",
            );
        }
    }
    s.push('\n');
    s.push_str(END);
    s
}

#[test]
fn docs_preset_tables_match_the_registry() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../docs/devices.md");
    let text = std::fs::read_to_string(&path).expect("docs/devices.md is readable");
    let expected = section(&rotorvib_human::all_presets());
    let (Some(a), Some(b)) = (text.find(BEGIN), text.find(END)) else {
        panic!("docs/devices.md lacks the generated preset section markers");
    };
    let current = &text[a..b + END.len()];
    if current != expected {
        if std::env::var_os("ROTORVIB_BLESS_DOCS").is_some() {
            let updated = format!("{}{}{}", &text[..a], expected, &text[b + END.len()..]);
            std::fs::write(&path, updated).expect("docs/devices.md is writable");
        } else {
            panic!(
                "docs/devices.md's preset tables differ from the registry; regenerate with \
                 ROTORVIB_BLESS_DOCS=1 (expected:\n{expected}\n)"
            );
        }
    }
}

#[test]
fn every_preset_is_listed_once_with_documented_parameters() {
    let list = rotorvib_human::all_presets();
    for (i, d) in list.iter().enumerate() {
        assert!(
            list[i + 1..].iter().all(|o| o.name != d.name),
            "{} listed twice",
            d.name
        );
        for p in d.parameters {
            assert!(
                !p.meaning.is_empty() && !p.unit.is_empty(),
                "{}.{}",
                d.name,
                p.name
            );
            // A default must lie in the parameter's own physical range.
            if let Presence::Default(v) = p.presence {
                assert!(
                    p.bounds.check(p.name, v).is_ok(),
                    "{}.{} default",
                    d.name,
                    p.name
                );
            }
            // An alternative names a parameter of the same preset that names it back.
            if let Presence::EitherOr(o) = p.presence {
                let other = d.parameter(o).expect("the alternative exists");
                assert_eq!(other.presence, Presence::EitherOr(p.name));
            }
        }
    }
}
