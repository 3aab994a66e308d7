//! The layout of the workspace's JSON ([`pretty`]): objects one key per line with two-space
//! indents, arrays of numbers on one line (`"wdot_std": [0.1, 0.2, 0.3]`), numbers in
//! serde_json's shortest round-trip form, so that the JSON of the command line and of the
//! paper reproduction reads alike.

use crate::Error;
use std::io::Write;

/// Pretty JSON with arrays of numbers on one line (`"wdot_std": [0.1, 0.2, 0.3]`) and objects
/// indented by two spaces. Numbers are serde_json's shortest round-trip form; non-finite
/// numbers become `null` (JSON has none), so map them to `None` first when that matters.
///
/// # Errors
/// [`Error::Compute`] if `value` cannot be serialised.
pub fn pretty<T: serde::Serialize + ?Sized>(value: &T) -> Result<String, Error> {
    let mut buf = Vec::new();
    let mut ser = serde_json::Serializer::with_formatter(&mut buf, InlineArrays::default());
    value
        .serialize(&mut ser)
        .map_err(|e| Error::Compute(format!("cannot serialise JSON: {e}")))?;
    String::from_utf8(buf).map_err(|e| Error::Compute(format!("JSON is not UTF-8: {e}")))
}

/// serde_json formatter of [`pretty`]: arrays inline unless they hold objects, objects one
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
        let s = pretty(&t).unwrap();
        assert_eq!(
            s,
            "{\n  \"a\": [[1.0, -2.5e-20], [0.1, 3.0]],\n  \"b\": null,\n  \"c\": [],\n  \"d\": [\n    {\n      \"x\": 1\n    }\n  ],\n  \"e\": 0.3333333333333333\n}"
        );
        let v: serde_json::Value = serde_json::from_str(&s).unwrap();
        assert_eq!(v["e"].as_f64().unwrap(), 1.0 / 3.0);
        let l = leverarm::array::config1(0.05).unwrap();
        let back: Layout = serde_json::from_str(&pretty(&l).unwrap()).unwrap();
        assert_eq!(back, l);
    }
}
