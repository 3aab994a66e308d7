//! The placement's unconstrained optimiser (limited-memory BFGS with a backtracking Armijo
//! line search) and the run control that bounds time and honours cancellation.

use super::Stop;
use std::cell::Cell;
use std::collections::VecDeque;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Time limit and cancellation, checked by every optimiser iteration.
pub(crate) struct Control<'a> {
    deadline: Option<Instant>,
    cancel: Option<&'a AtomicBool>,
    evaluations: Cell<u64>,
    stopped: Cell<Option<Stop>>,
}

impl<'a> Control<'a> {
    pub(crate) fn new(deadline: Option<Instant>, cancel: Option<&'a AtomicBool>) -> Self {
        Self {
            deadline,
            cancel,
            evaluations: Cell::new(0),
            stopped: Cell::new(None),
        }
    }

    /// Whether the run must stop now (latched: once stopped, always stopped).
    pub(crate) fn should_stop(&self) -> bool {
        if self.stopped.get().is_some() {
            return true;
        }
        if self.cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            self.stopped.set(Some(Stop::Cancelled));
        } else if self.deadline.is_some_and(|d| Instant::now() >= d) {
            self.stopped.set(Some(Stop::TimeLimit));
        }
        self.stopped.get().is_some()
    }

    /// Why the run stopped early, if it did.
    pub(crate) fn stop(&self) -> Option<Stop> {
        self.stopped.get()
    }

    /// Count one criterion evaluation.
    pub(crate) fn count(&self) {
        self.evaluations.set(self.evaluations.get() + 1);
    }

    /// Criterion evaluations so far.
    pub(crate) fn evaluations(&self) -> u64 {
        self.evaluations.get()
    }
}

/// Options of one L-BFGS run.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Lbfgs {
    pub max_iter: usize,
    pub memory: usize,
    /// Stop when the largest gradient component is below this.
    pub gtol: f64,
    /// Stop after three iterations in a row that lower the value by less than this,
    /// relative.
    pub ftol: f64,
}

impl Default for Lbfgs {
    fn default() -> Self {
        Self {
            max_iter: 300,
            memory: 12,
            gtol: 1e-11,
            ftol: 1e-13,
        }
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// The objective: value at `x` (`None` where it is not defined, e.g. not identifiable) and,
/// when asked, its gradient.
pub(crate) trait Objective {
    fn value(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> Option<f64>;
}

impl<F: FnMut(&[f64], Option<&mut [f64]>) -> Option<f64>> Objective for F {
    fn value(&mut self, x: &[f64], grad: Option<&mut [f64]>) -> Option<f64> {
        self(x, grad)
    }
}

/// Minimise `f` from `x` (updated in place); the final value, `None` when `f` is not defined
/// at the start.
pub(crate) fn lbfgs<O: Objective>(
    f: &mut O,
    x: &mut [f64],
    opts: &Lbfgs,
    control: &Control<'_>,
) -> Option<f64> {
    let n = x.len();
    let mut g = vec![0.0; n];
    control.count();
    let mut fx = f.value(x, Some(&mut g))?;
    if n == 0 {
        return Some(fx);
    }
    let mut hist: VecDeque<(Vec<f64>, Vec<f64>, f64)> = VecDeque::with_capacity(opts.memory);
    let (mut xt, mut gt, mut d) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut flat = 0;
    for _ in 0..opts.max_iter {
        if control.should_stop() {
            break;
        }
        let gmax = g.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        if gmax.is_nan() || gmax <= opts.gtol {
            break;
        }
        // two-loop recursion: d = −H g
        d.copy_from_slice(&g);
        let mut alphas = Vec::with_capacity(hist.len());
        for (s, y, rho) in hist.iter().rev() {
            let a = rho * dot(s, &d);
            for (di, yi) in d.iter_mut().zip(y) {
                *di -= a * yi;
            }
            alphas.push(a);
        }
        if let Some((s, y, _)) = hist.back() {
            let gamma = dot(s, y) / dot(y, y);
            d.iter_mut().for_each(|v| *v *= gamma);
        }
        for ((s, y, rho), a) in hist.iter().zip(alphas.iter().rev()) {
            let b = rho * dot(y, &d);
            for (di, si) in d.iter_mut().zip(s) {
                *di += (a - b) * si;
            }
        }
        d.iter_mut().for_each(|v| *v = -*v);
        let mut slope = dot(&d, &g);
        if slope.is_nan() || slope >= 0.0 {
            hist.clear();
            d.iter_mut().zip(&g).for_each(|(di, gi)| *di = -gi);
            slope = dot(&d, &g);
        }
        let mut step = if hist.is_empty() {
            (0.1 / gmax).min(1.0)
        } else {
            1.0
        };
        let mut accepted = None;
        for _ in 0..50 {
            for ((t, xi), di) in xt.iter_mut().zip(x.iter()).zip(&d) {
                *t = xi + step * di;
            }
            control.count();
            match f.value(&xt, Some(&mut gt)) {
                Some(ft) if ft <= fx + 1e-4 * step * slope => {
                    accepted = Some(ft);
                    break;
                }
                Some(_) => step *= 0.5,
                None => step *= 0.1,
            }
        }
        let Some(ft) = accepted else { break };
        let s: Vec<f64> = xt.iter().zip(x.iter()).map(|(a, b)| a - b).collect();
        let y: Vec<f64> = gt.iter().zip(&g).map(|(a, b)| a - b).collect();
        let sy = dot(&s, &y);
        if sy > 1e-12 * dot(&s, &s).sqrt() * dot(&y, &y).sqrt() {
            if hist.len() == opts.memory {
                hist.pop_front();
            }
            hist.push_back((s, y, 1.0 / sy));
        }
        let decrease = (fx - ft) / fx.abs().max(f64::MIN_POSITIVE);
        flat = if decrease < opts.ftol { flat + 1 } else { 0 };
        x.copy_from_slice(&xt);
        g.copy_from_slice(&gt);
        fx = ft;
        if flat >= 3 {
            break;
        }
    }
    Some(fx)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimises_the_rosenbrock_function() {
        let mut f = |x: &[f64], g: Option<&mut [f64]>| -> Option<f64> {
            let (a, b) = (x[0], x[1]);
            if let Some(g) = g {
                g[0] = -2.0 * (1.0 - a) - 400.0 * a * (b - a * a);
                g[1] = 200.0 * (b - a * a);
            }
            Some((1.0 - a).powi(2) + 100.0 * (b - a * a).powi(2))
        };
        let mut x = vec![-1.2, 1.0];
        let c = Control::new(None, None);
        let v = lbfgs(&mut f, &mut x, &Lbfgs::default(), &c).unwrap();
        assert!(v < 1e-18, "{v}");
        assert!((x[0] - 1.0).abs() < 1e-8 && (x[1] - 1.0).abs() < 1e-8);
        assert!(c.evaluations() > 10);
    }

    #[test]
    fn stops_when_cancelled() {
        let flag = AtomicBool::new(true);
        let c = Control::new(None, Some(&flag));
        let mut f = |x: &[f64], g: Option<&mut [f64]>| -> Option<f64> {
            if let Some(g) = g {
                g[0] = 2.0 * x[0];
            }
            Some(x[0] * x[0])
        };
        let mut x = vec![3.0];
        assert_eq!(lbfgs(&mut f, &mut x, &Lbfgs::default(), &c), Some(9.0));
        assert_eq!(c.stop(), Some(Stop::Cancelled));
    }
}
