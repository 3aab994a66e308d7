//! The picture of a designed layout: an SVG of three orthographic views (top: x–y, front:
//! x–z, side: y–z), each with the envelope drawn, the sensors as dots named `a1` … `aN` and
//! their sensing axes as arrows. An axis along a view's line of sight is drawn as ⊙ (towards
//! the viewer) or ⊗ (away). Every view has the same scale, so lengths compare across them.

use leverarm::array::{AccelArray, Layout};
use leverarm::placement::{Envelope, Outline};
use nalgebra::Vector3;
use svg::Document;
use svg::node::element::path::Data;
use svg::node::element::{Circle, Definitions, Line, Marker, Path, Rectangle, Text};

/// Side of one view, px.
const VIEW: f64 = 320.0;
/// Space around and between the views, px.
const MARGIN: f64 = 30.0;
/// An axis arrow's length as a fraction of the largest extent of the picture.
const ARROW: f64 = 0.12;

/// One orthographic view: which body axes go right and up, and which one faces the viewer.
struct View {
    title: &'static str,
    right: usize,
    up: usize,
    toward: usize,
}

const VIEWS: [View; 3] = [
    View {
        title: "top: x right, y up (z toward you)",
        right: 0,
        up: 1,
        toward: 2,
    },
    View {
        title: "front: x right, z up (y away)",
        right: 0,
        up: 2,
        toward: 1,
    },
    View {
        title: "side: y right, z up (x toward you)",
        right: 1,
        up: 2,
        toward: 0,
    },
];

/// The SVG document of `layout` in `envelope`, as text.
pub fn layout_svg(layout: &Layout, envelope: &Envelope) -> String {
    let (mut lo, mut hi) = envelope.bounds();
    for s in layout.sensors() {
        lo = lo.inf(s.position());
        hi = hi.sup(s.position());
    }
    let extent = (hi - lo).max().max(f64::MIN_POSITIVE);
    let arrow = ARROW * extent;
    // room for an arrow beyond the outermost sensor
    let (lo, hi) = (lo.add_scalar(-arrow), hi.add_scalar(arrow));
    let span = (hi - lo).max();
    let frame = Frame {
        scale: VIEW / span,
        centre: (lo + hi) / 2.0,
        arrow,
    };

    let width = 3.0 * VIEW + 4.0 * MARGIN;
    let height = VIEW + 2.0 * MARGIN + 20.0;
    let mut doc = Document::new()
        .set("viewBox", (0, 0, width, height))
        .set("width", width)
        .set("height", height)
        .set("font-family", "sans-serif")
        .set("font-size", 10)
        .add(arrow_head())
        .add(
            Rectangle::new()
                .set("width", width)
                .set("height", height)
                .set("fill", "white"),
        );
    for (k, view) in VIEWS.iter().enumerate() {
        doc = draw_view(doc, layout, envelope, view, k, &frame);
    }
    let note = format!(
        "{} sensors; arrows: sensing axes ({:.3} m long); grey: the envelope",
        layout.len(),
        arrow
    );
    doc = doc.add(
        Text::new(note)
            .set("x", MARGIN)
            .set("y", height - 8.0)
            .set("fill", "#555"),
    );
    doc.to_string()
}

/// What every view shares: px per m, the body point at the views' centres, the arrows'
/// length (m).
struct Frame {
    scale: f64,
    centre: Vector3<f64>,
    arrow: f64,
}

/// View `k` of the picture: its box and title, the envelope, every sensor.
fn draw_view(
    mut doc: Document,
    layout: &Layout,
    envelope: &Envelope,
    view: &View,
    k: usize,
    frame: &Frame,
) -> Document {
    let (scale, centre) = (frame.scale, &frame.centre);
    let x0 = MARGIN + k as f64 * (VIEW + MARGIN);
    let y0 = MARGIN + 10.0;
    // body point → pixel of this view (y of the picture grows downwards)
    let px = |p: &Vector3<f64>| {
        (
            x0 + VIEW / 2.0 + (p[view.right] - centre[view.right]) * scale,
            y0 + VIEW / 2.0 - (p[view.up] - centre[view.up]) * scale,
        )
    };
    doc = doc
        .add(
            Rectangle::new()
                .set("x", x0)
                .set("y", y0)
                .set("width", VIEW)
                .set("height", VIEW)
                .set("fill", "none")
                .set("stroke", "#bbb"),
        )
        .add(
            Text::new(view.title)
                .set("x", x0)
                .set("y", y0 - 6.0)
                .set("font-size", 11),
        );
    doc = draw_envelope(doc, &envelope.outline(), &px, scale);
    for (i, s) in layout.sensors().iter().enumerate() {
        doc = draw_sensor(
            doc,
            i,
            s.position(),
            &s.axis().into_inner(),
            view,
            frame,
            &px,
        );
    }
    doc
}

/// Sensor `i` at `position` with sensing axis `a` in one view: its axis as an arrow (⊙ or ⊗
/// along the line of sight), a dot and its name.
fn draw_sensor(
    mut doc: Document,
    i: usize,
    position: &Vector3<f64>,
    a: &Vector3<f64>,
    view: &View,
    frame: &Frame,
    px: &impl Fn(&Vector3<f64>) -> (f64, f64),
) -> Document {
    let (arrow, scale) = (frame.arrow, frame.scale);
    let (x, y) = px(position);
    let tip = position + a * arrow;
    let (tx, ty) = px(&tip);
    if ((tx - x).powi(2) + (ty - y).powi(2)).sqrt() > 0.2 * arrow * scale {
        doc = doc.add(
            Line::new()
                .set("x1", x)
                .set("y1", y)
                .set("x2", tx)
                .set("y2", ty)
                .set("stroke", "#c03")
                .set("stroke-width", 1.5)
                .set("marker-end", "url(#head)"),
        );
    } else {
        // along the line of sight: ⊙ towards the viewer, ⊗ away
        doc = doc.add(
            Circle::new()
                .set("cx", x)
                .set("cy", y)
                .set("r", 6)
                .set("fill", "none")
                .set("stroke", "#c03"),
        );
        if a[view.toward] < 0.0 {
            let d = Data::new()
                .move_to((x - 4.0, y - 4.0))
                .line_to((x + 4.0, y + 4.0))
                .move_to((x - 4.0, y + 4.0))
                .line_to((x + 4.0, y - 4.0));
            doc = doc.add(Path::new().set("d", d).set("stroke", "#c03"));
        }
    }
    doc.add(
        Circle::new()
            .set("cx", x)
            .set("cy", y)
            .set("r", 2.5)
            .set("fill", "#024"),
    )
    .add(
        Text::new(format!("a{}", i + 1))
            .set("x", x + 4.0)
            .set("y", y + 12.0)
            .set("fill", "#024"),
    )
}

/// The arrow head marker `#head`.
fn arrow_head() -> Definitions {
    let head = Path::new().set("d", "M0,0 L8,3 L0,6 z").set("fill", "#c03");
    Definitions::new().add(
        Marker::new()
            .set("id", "head")
            .set("markerWidth", 8)
            .set("markerHeight", 6)
            .set("refX", 7)
            .set("refY", 3)
            .set("orient", "auto")
            .set("markerUnits", "userSpaceOnUse")
            .add(head),
    )
}

fn draw_envelope(
    mut doc: Document,
    outline: &Outline,
    px: &dyn Fn(&Vector3<f64>) -> (f64, f64),
    scale: f64,
) -> Document {
    let grey = |e: Line| {
        e.set("stroke", "#999")
            .set("stroke-width", 1)
            .set("stroke-dasharray", "4 3")
    };
    match outline {
        Outline::Edges(edges) => {
            for [a, b] in edges {
                let ((x1, y1), (x2, y2)) = (px(a), px(b));
                doc = doc.add(grey(
                    Line::new()
                        .set("x1", x1)
                        .set("y1", y1)
                        .set("x2", x2)
                        .set("y2", y2),
                ));
            }
        }
        Outline::Sphere { centre, radius } => {
            let (x, y) = px(centre);
            doc = doc.add(
                Circle::new()
                    .set("cx", x)
                    .set("cy", y)
                    .set("r", radius * scale)
                    .set("fill", "none")
                    .set("stroke", "#999")
                    .set("stroke-dasharray", "4 3"),
            );
        }
        Outline::Points(points) => {
            for p in points {
                let (x, y) = px(p);
                let d = Data::new()
                    .move_to((x - 3.0, y))
                    .line_to((x + 3.0, y))
                    .move_to((x, y - 3.0))
                    .line_to((x, y + 3.0));
                doc = doc.add(Path::new().set("d", d).set("stroke", "#999"));
            }
        }
        _ => {}
    }
    doc
}

#[cfg(test)]
mod tests {
    use super::*;
    use leverarm::array::config1;

    #[test]
    fn three_views_with_every_sensor_and_the_envelope() {
        let layout = config1(0.05).unwrap();
        let envelope = Envelope::cube(0.05).unwrap();
        let svg = layout_svg(&layout, &envelope);
        assert!(svg.starts_with("<svg"), "{}", &svg[..40]);
        for title in ["top: x right", "front: x right", "side: y right"] {
            assert!(svg.contains(title), "{title}");
        }
        // a name per sensor per view, and 12 dashed edges per view
        let named = |name: &str| svg.lines().filter(|l| l.trim() == name).count();
        assert_eq!(named("a1"), 3);
        assert_eq!(named("a6"), 3);
        assert_eq!(svg.matches("stroke-dasharray=\"4 3\"").count(), 36);
        // every number is finite
        assert!(!svg.contains("NaN") && !svg.contains("inf"));
    }
}
