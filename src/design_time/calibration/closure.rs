//! Tilt closure between consecutive poses at rest, and the gyro scale it fixes.
//!
//! Between the end of one interval at rest and the start of the next, the gyros'
//! rate integrates to the rotation `R` of the body; the gravity the accelerometers see
//! at the start of the second, `f₁`, must be `Rᵀ f₀`. The angle between the two is the
//! closure error. Scaling every gyro gain by `λ` (the scale gauge of the per-sample model,
//! which the readings alone cannot fix) scales the integrated angles by `1/λ`; the closure
//! fixes it (`docs/calibration.md` §2).

use super::params::Params;
use super::problem::{Nuisances, Problem, gyro_rate};
use super::rest::RestSummary;
use nalgebra::{Rotation3, Vector3};

/// One transition between consecutive intervals at rest.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct Transition {
    /// The window at the end of the first interval.
    pub from_window: usize,
    /// The window at the start of the second.
    pub to_window: usize,
    /// Samples integrated (from the middle of one window to the middle of the other).
    pub samples: (usize, usize),
}

/// The transitions between consecutive intervals at rest at most `max_gap` seconds apart
/// whose gyro channels all stay within range.
pub(crate) fn transitions(pr: &Problem, rest: &RestSummary, max_gap: f64) -> Vec<Transition> {
    let t = pr.log.time();
    let mut out = Vec::new();
    for p in 1..rest.intervals.len() {
        let gap = t[rest.intervals[p].0] - t[rest.intervals[p - 1].1 - 1];
        if gap > max_gap {
            continue;
        }
        let last = pr.windows.iter().rposition(|w| w.interval == p - 1);
        let first = pr.windows.iter().position(|w| w.interval == p);
        let (Some(a), Some(b)) = (last, first) else {
            continue;
        };
        let (wa, wb) = (&pr.windows[a], &pr.windows[b]);
        let samples = ((wa.range.0 + wa.range.1) / 2, (wb.range.0 + wb.range.1) / 2);
        let clipped = (samples.0..samples.1).any(|s| {
            pr.log
                .gyro(s)
                .iter()
                .enumerate()
                .any(|(ch, &g)| !pr.gyro_valid(ch, g))
        });
        if !clipped {
            out.push(Transition {
                from_window: a,
                to_window: b,
                samples,
            });
        }
    }
    out
}

/// The closure error vector of one transition with every rate multiplied by `rate_scale`:
/// `f̂₁ × (Rᵀ f̂₀)`, whose length is the sine of the closure angle.
pub(crate) fn closure_error(
    p: &Params,
    pr: &Problem,
    x: &Nuisances,
    tr: &Transition,
    rate_scale: f64,
) -> Option<Vector3<f64>> {
    let t = pr.log.time();
    let mut r = Rotation3::identity();
    for s in tr.samples.0..tr.samples.1 {
        let w = gyro_rate(p, pr, s, false)?;
        r *= Rotation3::new(w * (rate_scale * (t[s + 1] - t[s])));
    }
    let f0 = x.window_force[tr.from_window].normalize();
    let f1 = x.window_force[tr.to_window].normalize();
    Some(f1.cross(&(r.transpose() * f0)))
}

/// Closure angles (rad) of every transition at the rates as they are.
pub(crate) fn closure_angles(
    p: &Params,
    pr: &Problem,
    x: &Nuisances,
    trs: &[Transition],
) -> Vec<f64> {
    trs.iter()
        .filter_map(|tr| closure_error(p, pr, x, tr, 1.0))
        .map(|e| e.norm().clamp(0.0, 1.0).asin())
        .collect()
}

/// The rate scale `s` (rates times `s`, gyro gains divided by it) that best closes every
/// transition, by Gauss–Newton on `Σ |e(s)|²`, with its standard error from the scatter of
/// the closure errors; `None` without transitions.
pub(crate) fn fit_rate_scale(
    p: &Params,
    pr: &Problem,
    x: &Nuisances,
    trs: &[Transition],
) -> Option<(f64, f64)> {
    if trs.is_empty() {
        return None;
    }
    let mut s = 1.0;
    let h = 1e-6;
    let mut last = (0.0, 0.0, 0usize);
    for _ in 0..20 {
        let (mut jtj, mut jte, mut ss, mut used) = (0.0, 0.0, 0.0, 0usize);
        for tr in trs {
            let (Some(e), Some(ep), Some(em)) = (
                closure_error(p, pr, x, tr, s),
                closure_error(p, pr, x, tr, s + h),
                closure_error(p, pr, x, tr, s - h),
            ) else {
                continue;
            };
            let d = (ep - em) / (2.0 * h);
            jtj += d.norm_squared();
            jte += d.dot(&e);
            ss += e.norm_squared();
            used += 1;
        }
        if jtj <= 0.0 || used == 0 {
            return None;
        }
        let step = -jte / jtj;
        s += step;
        last = (jtj, ss, used);
        if step.abs() < 1e-12 {
            break;
        }
    }
    let (jtj, ss, used) = last;
    // each error has two free components (it is orthogonal to gravity)
    let dof = (2 * used).saturating_sub(1).max(1) as f64;
    Some((s, (ss / dof / jtj).sqrt()))
}
