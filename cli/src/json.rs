//! JSON output: [`to_json`] (pretty, arrays of numbers on one line, shortest round-trip
//! numbers) and the helpers that shape library values for it.

use crate::error::CliError;
use nalgebra::Vector3;
use std::io::Write;

/// `Some(x)` when `x` is finite, for JSON (which has no infinity or NaN: `None` → `null`).
pub fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// A 3×3 matrix as an array of rows, for JSON.
pub fn rows(m: &nalgebra::Matrix3<f64>) -> [[f64; 3]; 3] {
    [0, 1, 2].map(|r| [m[(r, 0)], m[(r, 1)], m[(r, 2)]])
}

/// A 3-vector as an array, for JSON.
pub fn arr3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// Pretty JSON with arrays of numbers on one line (`"wdot_std": [0.1, 0.2, 0.3]`) and objects
/// indented by two spaces. Numbers are serde_json's shortest round-trip form; non-finite
/// numbers become `null` (JSON has none), so map them to `None` first ([`finite`]) when that
/// matters.
///
/// # Errors
/// [`CliError::Compute`] if `value` cannot be serialised.
pub fn to_json<T: serde::Serialize + ?Sized>(value: &T) -> Result<String, CliError> {
    let mut buf = Vec::new();
    let mut ser = serde_json::Serializer::with_formatter(&mut buf, InlineArrays::default());
    value
        .serialize(&mut ser)
        .map_err(|e| CliError::Compute(format!("cannot serialise JSON: {e}")))?;
    String::from_utf8(buf).map_err(|e| CliError::Compute(format!("JSON is not UTF-8: {e}")))
}

/// serde_json formatter of [`to_json`]: arrays inline unless they hold objects, objects one
/// key per line, two-space indents.
#[derive(Debug, Default)]
struct InlineArrays {
    /// The open containers, innermost last.
    frames: Vec<Frame>,
}

#[derive(Debug, Clone, Copy)]
struct Frame {
    /// An object (else an array).
    object: bool,
    /// Object: has a key yet. Array: holds objects, so it is written one element per line.
    broken: bool,
}

impl InlineArrays {
    fn newline<W: ?Sized + Write>(&self, w: &mut W) -> std::io::Result<()> {
        w.write_all(b"\n")?;
        for _ in self.frames.iter().filter(|f| f.object || f.broken) {
            w.write_all(b"  ")?;
        }
        Ok(())
    }
}

impl serde_json::ser::Formatter for InlineArrays {
    fn begin_array<W: ?Sized + Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        self.frames.push(Frame {
            object: false,
            broken: false,
        });
        w.write_all(b"[")
    }

    fn end_array<W: ?Sized + Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        if self.frames.pop().is_some_and(|f| f.broken) {
            self.newline(w)?;
        }
        w.write_all(b"]")
    }

    fn begin_array_value<W: ?Sized + Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        match (first, self.frames.last()) {
            (true, _) => Ok(()),
            (false, Some(f)) if f.broken => w.write_all(b","),
            (false, _) => w.write_all(b", "),
        }
    }

    fn end_array_value<W: ?Sized + Write>(&mut self, _w: &mut W) -> std::io::Result<()> {
        Ok(())
    }

    fn begin_object<W: ?Sized + Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        if let Some(f) = self.frames.last_mut()
            && !f.object
        {
            f.broken = true;
            self.newline(w)?;
        }
        self.frames.push(Frame {
            object: true,
            broken: false,
        });
        w.write_all(b"{")
    }

    fn end_object<W: ?Sized + Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        if self.frames.pop().is_some_and(|f| f.broken) {
            self.newline(w)?;
        }
        w.write_all(b"}")
    }

    fn begin_object_key<W: ?Sized + Write>(
        &mut self,
        w: &mut W,
        first: bool,
    ) -> std::io::Result<()> {
        if !first {
            w.write_all(b",")?;
        }
        if let Some(f) = self.frames.last_mut() {
            f.broken = true;
        }
        self.newline(w)
    }

    fn begin_object_value<W: ?Sized + Write>(&mut self, w: &mut W) -> std::io::Result<()> {
        w.write_all(b": ")
    }

    fn end_object_value<W: ?Sized + Write>(&mut self, _w: &mut W) -> std::io::Result<()> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use leverarm::array::Layout;

    #[test]
    fn json_has_inline_arrays_and_round_trips() {
        #[derive(serde::Serialize)]
        struct T {
            a: [[f64; 2]; 2],
            b: Option<f64>,
            c: Vec<[f64; 3]>,
            d: Vec<L>,
            e: f64,
        }
        #[derive(serde::Serialize)]
        struct L {
            x: u8,
        }
        let t = T {
            a: [[1.0, -2.5e-20], [0.1, 3.0]],
            b: None,
            c: vec![],
            d: vec![L { x: 1 }],
            e: 1.0 / 3.0,
        };
        let s = to_json(&t).unwrap();
        assert_eq!(
            s,
            "{\n  \"a\": [[1.0, -2.5e-20], [0.1, 3.0]],\n  \"b\": null,\n  \"c\": [],\n  \"d\": [\n    {\n      \"x\": 1\n    }\n  ],\n  \"e\": 0.3333333333333333\n}"
        );
        let v: serde_json::Value = serde_json::from_str(&s).unwrap();
        assert_eq!(v["e"].as_f64().unwrap(), 1.0 / 3.0);
        let l = leverarm::array::config1(0.05).unwrap();
        let back: Layout = serde_json::from_str(&to_json(&l).unwrap()).unwrap();
        assert_eq!(back, l);
    }
}
