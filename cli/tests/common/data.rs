//! The inputs of the end-to-end tests: a body motion, readings CSVs of a layout (corrupted
//! where asked), JSON helpers.

use leverarm::array::{AccelArray, Layout};
use leverarm::model::readings;
use nalgebra::Vector3;

/// σ = 1e-4 g, the CLI's default accelerometer noise (m/s²).
pub const SIGMA: f64 = 9.80665e-4;

/// A body motion at sample k: specific force, rate, angular acceleration.
pub fn motion(k: usize) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let t = k as f64 * 0.01;
    let f = Vector3::new(
        0.3 * (2.1 * t).sin(),
        -0.2 + 0.1 * (0.7 * t).cos(),
        -9.8 + 0.5 * (3.0 * t).sin(),
    );
    let w = Vector3::new(
        1.5 * (1.3 * t + 0.2).sin(),
        -2.0 * (0.9 * t).cos(),
        0.7 + 0.4 * (2.7 * t).sin(),
    );
    let wd = Vector3::new(
        4.0 * (1.1 * t).cos(),
        -3.0 * (2.3 * t + 1.0).sin(),
        2.5 * (0.5 * t).sin() - 1.0,
    );
    (f, w, wd)
}

pub const ROWS: usize = 60;

/// A CSV of noise-free readings of `layout` for [`motion`]: columns in a scrambled order
/// with an extra column, `t` and `wx,wy,wz` included. `corrupt` replaces one cell
/// (line number, column name, text).
pub fn readings_csv(layout: &Layout, corrupt: Option<(usize, &str, &str)>) -> String {
    let n = layout.len();
    let mut names: Vec<String> = (1..=n).rev().map(|i| format!("a{i}")).collect();
    names.insert(1, "wz".into());
    names.insert(2, "t".into());
    names.insert(3, "note".into());
    names.push("wx".into());
    names.insert(4, "wy".into());
    let mut text = names.join(",") + "\n";
    for k in 0..ROWS {
        let (f, w, wd) = motion(k);
        let a = readings(layout, &f, &w, &wd);
        let line = k + 2;
        let cells: Vec<String> = names
            .iter()
            .map(|name| {
                if let Some((l, c, v)) = corrupt
                    && l == line
                    && c == name
                {
                    return v.to_owned();
                }
                match name.as_str() {
                    "t" => format!("{}", k as f64 * 0.01),
                    "note" => "x".to_owned(),
                    "wx" => format!("{}", w.x),
                    "wy" => format!("{}", w.y),
                    "wz" => format!("{}", w.z),
                    a_i => {
                        let i: usize = a_i[1..].parse().unwrap();
                        format!("{:e}", a[i - 1])
                    }
                }
            })
            .collect();
        text += &cells.join(",");
        text += "\n";
    }
    text
}

pub fn json(text: &str) -> serde_json::Value {
    serde_json::from_str(text).unwrap_or_else(|e| panic!("not JSON ({e}): {text}"))
}

pub fn vec3(v: &serde_json::Value) -> [f64; 3] {
    let a = v.as_array().unwrap_or_else(|| panic!("not an array: {v}"));
    assert_eq!(a.len(), 3);
    [0, 1, 2].map(|k| a[k].as_f64().unwrap())
}

pub fn mat3(v: &serde_json::Value) -> [[f64; 3]; 3] {
    let a = v.as_array().unwrap_or_else(|| panic!("not an array: {v}"));
    assert_eq!(a.len(), 3);
    [0, 1, 2].map(|r| vec3(&a[r]))
}

pub fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(a.abs())
}

/// A candidates layout file's text: twelve footprints, the corners of a 10 cm cube and four
/// edge midpoints, with mixed axes.
pub fn cube_candidates_json() -> String {
    let corners = [
        (1, 1, 1),
        (1, 1, -1),
        (1, -1, 1),
        (1, -1, -1),
        (-1, 1, 1),
        (-1, 1, -1),
        (-1, -1, 1),
        (-1, -1, -1),
        (0, 1, 1),
        (0, -1, -1),
        (1, 0, -1),
        (-1, 0, 1),
    ];
    let mut text = String::from("{\"accelerometers\": [");
    for (k, (x, y, z)) in corners.into_iter().enumerate() {
        let axis = ["[1, 0, 0]", "[0, 1, 0]", "[0, 0, 1]"][k % 3];
        if k > 0 {
            text += ",";
        }
        text += &format!(
            "{{\"position\": [{}, {}, {}], \"axis\": {axis}}}",
            0.05 * f64::from(x),
            0.05 * f64::from(y),
            0.05 * f64::from(z)
        );
    }
    text + "]}"
}

/// The layout a command wrote to `path` (JSON).
pub fn layout_file(path: &std::path::Path) -> Layout {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}
