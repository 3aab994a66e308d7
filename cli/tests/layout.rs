//! `leverarm layout` end to end: JSON round trips through `--layout`, axes normalised, noise
//! kept, numbers bit for bit.

mod common;

use leverarm::array::{Layout, config1, config2, tetrahedron};

use common::data::*;
use common::{leverarm, ok, write};

// ------------------------------------------------------------------------------------------
// layout
// ------------------------------------------------------------------------------------------

#[test]
fn layout_json_round_trips_through_layout_option() {
    let dir = tempfile::tempdir().unwrap();
    for (preset, layout) in [
        ("config1", config1(0.05).unwrap()),
        ("config2", config2(0.05).unwrap()),
        ("tetrahedron", tetrahedron(0.05).unwrap()),
    ] {
        let printed = ok(&leverarm(
            dir.path(),
            &["layout", "--preset", preset, "--arm", "0.05"],
        ));
        let parsed: Layout = serde_json::from_str(&printed).unwrap();
        assert_eq!(parsed, layout, "{preset}: bit-for-bit equal");

        // JSON file → the same output
        write(dir.path(), "l.json", &printed);
        let again = ok(&leverarm(dir.path(), &["layout", "--layout", "l.json"]));
        assert_eq!(again, printed, "{preset} via JSON");

        // TOML file, and a file without an extension holding TOML, → the same output
        let toml_text = toml::to_string(&layout).unwrap();
        write(dir.path(), "l.toml", &toml_text);
        write(dir.path(), "l", &toml_text);
        for name in ["l.toml", "l"] {
            let out = ok(&leverarm(dir.path(), &["layout", "--layout", name]));
            assert_eq!(out, printed, "{preset} via {name}");
        }
    }
}

#[test]
fn layout_file_normalises_axes_and_keeps_noise() {
    let dir = tempfile::tempdir().unwrap();
    write(
        dir.path(),
        "l.json",
        r#"{"accelerometers":[{"position":[0,0,0],"axis":[0,3,4],"noise_std":0.002},
            {"position":[1,0,0],"axis":[0,0,-2]}]}"#,
    );
    let printed = ok(&leverarm(dir.path(), &["layout", "--layout", "l.json"]));
    let v = json(&printed);
    assert_eq!(vec3(&v["accelerometers"][0]["axis"]), [0.0, 0.6, 0.8]);
    assert_eq!(v["accelerometers"][0]["noise_std"].as_f64(), Some(0.002));
    assert_eq!(vec3(&v["accelerometers"][1]["axis"]), [0.0, 0.0, -1.0]);
    assert!(v["accelerometers"][1].get("noise_std").is_none());
}

#[test]
fn layout_numbers_round_trip_bit_for_bit() {
    // numbers whose shortest decimal form is long, and that a fast float parser mis-rounds
    let xs = [
        0.1 + 0.2,
        7.850462293418881e-16,
        1.0 / 3.0,
        -2.0f64.sqrt() / 7.0,
    ];
    let dir = tempfile::tempdir().unwrap();
    let text = format!(
        r#"{{"accelerometers":[{{"position":[{:?},{:?},{:?}],"axis":[0,0,1]}},{{"position":[{:?},0,0],"axis":[1,0,0]}}]}}"#,
        xs[0], xs[1], xs[2], xs[3]
    );
    write(dir.path(), "l.json", &text);
    let v = json(&ok(&leverarm(
        dir.path(),
        &["layout", "--layout", "l.json"],
    )));
    let p0 = vec3(&v["accelerometers"][0]["position"]);
    let p1 = vec3(&v["accelerometers"][1]["position"]);
    for (got, want) in [p0[0], p0[1], p0[2], p1[0]].iter().zip(xs) {
        assert_eq!(got.to_bits(), want.to_bits(), "{got:?} vs {want:?}");
    }
}
