//! The period-synchronous estimator of the frequency-threshold strategy (the parent module's
//! docs): per-sample sums and the Schmitt trigger, period boundaries and the trusted estimate.

use super::super::to_f64;
use super::{AXIS_SWITCH_RATIO, FIRST_REFRESH, Params, RING, SCHMITT_FRACTION, VibrationEstimate};
use nalgebra::{Matrix3, RealField, Vector3};

/// Plain sums of `n` rate samples about the reference: `Σ d`, the upper triangle of
/// `Σ d dᵀ` (xx, xy, xz, yy, yz, zz) and `Σ (Δ³d_a)²`, the squared third differences on the
/// tracked axis (white noise of variance σ² gives 20σ² per sample, a sinusoid sampled `n`
/// times per period `(2 sin(π/n))⁶` times its variance: 0.55 at 6.7 samples per period,
/// 1e-3 at 20).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sums<T: RealField + Copy> {
    n: u64,
    s1: Vector3<T>,
    s2: [T; 6],
    rough: T,
}

impl<T: RealField + Copy> Sums<T> {
    fn zero() -> Self {
        Self {
            n: 0,
            s1: Vector3::zeros(),
            s2: [T::zero(); 6],
            rough: T::zero(),
        }
    }

    /// One sample `d` with third difference `dd` on the tracked axis: four adds and seven
    /// multiply-adds.
    #[inline(always)]
    fn add(&mut self, d: &Vector3<T>, dd: T) {
        self.n += 1;
        self.s1 += d;
        self.rough += dd * dd;
        let s = &mut self.s2;
        s[0] += d.x * d.x;
        s[1] += d.x * d.y;
        s[2] += d.x * d.z;
        s[3] += d.y * d.y;
        s[4] += d.y * d.z;
        s[5] += d.z * d.z;
    }

    fn merge(&mut self, o: &Self) {
        self.n += o.n;
        self.s1 += o.s1;
        self.rough += o.rough;
        for (a, b) in self.s2.iter_mut().zip(&o.s2) {
            *a += *b;
        }
    }

    /// The white-noise variance per sample the third differences imply, an upper bound (the
    /// signal adds to it).
    fn noise(&self) -> T {
        if self.n == 0 {
            return T::zero();
        }
        let twenty: T = nalgebra::convert(20.0);
        self.rough / (twenty * count::<T>(self.n))
    }

    /// Re-express the sums about a reference moved by `delta`: `d' = d − δ`.
    fn recentre(&mut self, delta: &Vector3<T>) {
        let n: T = count(self.n);
        let m = outer(&self.s1, delta);
        let dd = outer(delta, delta);
        let s2 = self.second() - m - m.transpose() + dd * n;
        self.s2 = upper(&s2);
        self.s1 -= delta * n;
    }

    /// Halve the weight of every sample (forget old bootstrap data).
    fn halve(&mut self) {
        let half: T = nalgebra::convert(0.5);
        self.n /= 2;
        self.s1 *= half;
        self.rough *= half;
        for s in &mut self.s2 {
            *s *= half;
        }
    }

    fn second(&self) -> Matrix3<T> {
        let s = &self.s2;
        Matrix3::new(s[0], s[1], s[2], s[1], s[3], s[4], s[2], s[4], s[5])
    }
}

/// An upward zero crossing of the trigger signal between samples `k − 1` and `k`, at
/// `t = k − 1 + frac` (samples), moved later by `shift` samples when the centre moved.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Crossing<T: RealField + Copy> {
    k: u64,
    frac: T,
    /// `d` at samples `k − 1` and `k`.
    before: Vector3<T>,
    after: Vector3<T>,
    /// `x_k − x_{k−1} > 0`, per sample.
    slope: T,
    shift: T,
}

impl<T: RealField + Copy> Crossing<T> {
    /// `d` interpolated at the crossing.
    fn value(&self) -> Vector3<T> {
        self.before + (self.after - self.before) * self.frac
    }
}

/// One completed period: length (samples), mean rate (absolute), covariance and the noise
/// variance per sample on the tracked axis ([`Sums::noise`]).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Period<T: RealField + Copy> {
    length: T,
    mean: Vector3<T>,
    covariance: Matrix3<T>,
    noise: T,
}

/// What one sample did to the estimator.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Event {
    Quiet,
    /// A period closed; `trusted` when the estimate is trusted from this period on.
    Period {
        trusted: bool,
    },
    /// No boundary in time: periodicity lost.
    Lost,
}

/// The estimator's state (the parent module's docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Tracker<T: RealField + Copy> {
    // touched every sample
    reference: Vector3<T>,
    axis: usize,
    level: T,
    band: T,
    /// The trigger signal `y`: `x` smoothed with coefficient `alpha`.
    y: T,
    alpha: T,
    /// `d_a` of the last three samples, for the third difference.
    hist: [T; 3],
    active: bool,
    armed: bool,
    prev: Vector3<T>,
    since: Sums<T>,
    pub(super) samples: u64,
    next_event: u64,
    // touched at events only
    period: Sums<T>,
    boot: Sums<T>,
    pending: Option<Crossing<T>>,
    start: Option<Crossing<T>>,
    deadline: u64,
    next_refresh: u64,
    ring: [Period<T>; RING],
    head: usize,
    pub(super) run: u32,
    pub(super) estimate: Option<VibrationEstimate<T>>,
}

/// The third difference `x_k − 3x_{k−1} + 3x_{k−2} − x_{k−3}` of the tracked component from
/// `x_k` and the history `[x_{k−1}, x_{k−2}, x_{k−3}]`.
#[inline(always)]
fn third_difference<T: RealField + Copy>(x: T, h1: T, h2: T, h3: T) -> T {
    let three: T = nalgebra::convert(3.0);
    (x - h3) - three * (h1 - h2)
}

/// `n` as `T`.
fn count<T: RealField + Copy>(n: u64) -> T {
    nalgebra::convert(n as f64)
}

fn outer<T: RealField + Copy>(a: &Vector3<T>, b: &Vector3<T>) -> Matrix3<T> {
    a * b.transpose()
}

fn upper<T: RealField + Copy>(m: &Matrix3<T>) -> [T; 6] {
    [
        m[(0, 0)],
        m[(0, 1)],
        m[(0, 2)],
        m[(1, 1)],
        m[(1, 2)],
        m[(2, 2)],
    ]
}

impl<T: RealField + Copy> Tracker<T> {
    pub(super) fn new() -> Self {
        let z = Vector3::zeros();
        Self {
            reference: z,
            axis: 0,
            level: T::zero(),
            band: T::zero(),
            y: T::zero(),
            alpha: T::one(),
            hist: [T::zero(); 3],
            active: false,
            armed: false,
            prev: z,
            since: Sums::zero(),
            samples: 0,
            // the first sample takes the full step, which initialises the history
            next_event: 0,
            period: Sums::zero(),
            boot: Sums::zero(),
            pending: None,
            start: None,
            deadline: u64::MAX,
            next_refresh: FIRST_REFRESH,
            ring: [Period {
                length: T::zero(),
                mean: z,
                covariance: Matrix3::zeros(),
                noise: T::zero(),
            }; RING],
            head: 0,
            run: 0,
            estimate: None,
        }
    }

    /// The rate of the last sample (rad/s), the one a dropped sample is held at.
    pub(super) fn held(&self) -> Vector3<T> {
        self.reference + self.prev
    }

    /// One finite gyro sample (rad/s): the per-sample work of the module docs, and the
    /// boundary and timer work when due.
    ///
    /// Most samples are quiet: no crossing, no boundary, no arming, no timer. Those take a
    /// path with no call and no decision in it; any sample that might be another kind (the
    /// test is conservative: it may send a quiet sample too) is stepped by
    /// [`Self::step_any`], which does the same arithmetic in the same order, so which path a
    /// sample takes changes no bit of the state.
    #[inline(always)]
    pub(super) fn step(&mut self, p: &Params<T>, w: &Vector3<T>) -> Event {
        let k = self.samples;
        let d = w - self.reference;
        let xa = self.tracked(&d);
        let py = self.y;
        let y = self.trigger(xa);
        // armed: a crossing needs py ≤ 0 < y and a boundary y > band ≥ 0, so any y above
        // this limit may be either; disarmed: y below −band may arm the trigger. The first
        // sample is due at once (`next_event` starts at 0).
        let zero = T::zero();
        let limit = if py <= zero { zero } else { self.band };
        let eventful = if self.armed {
            y > limit
        } else {
            y < -self.band
        };
        if eventful | (k + 1 >= self.next_event) {
            return self.step_any(p, w.x, w.y, w.z);
        }
        self.samples = k + 1;
        let [h1, h2, h3] = self.hist;
        let dd = third_difference(xa, h1, h2, h3);
        self.hist = [xa, h1, h2];
        self.y = y;
        self.since.add(&d, dd);
        self.prev = d;
        Event::Quiet
    }

    /// The trigger signal after a sample whose tracked component is `xa`: `x − level` smoothed
    /// with coefficient `alpha`.
    #[inline(always)]
    fn trigger(&self, xa: T) -> T {
        let py = self.y;
        py + self.alpha * (xa - self.level - py)
    }

    /// The tracked component of `d`, a select rather than an index so that `d` stays in
    /// registers.
    #[inline(always)]
    fn tracked(&self, d: &Vector3<T>) -> T {
        match self.axis {
            0 => d.x,
            1 => d.y,
            _ => d.z,
        }
    }

    /// [`Self::step`] for any sample: the first, a crossing, an arming, a boundary or a timer
    /// event.
    #[cold]
    #[inline(never)]
    fn step_any(&mut self, p: &Params<T>, wx: T, wy: T, wz: T) -> Event {
        // the rate by components: passed in registers, so the quiet path never stores it
        let k = self.samples;
        self.samples = k + 1;
        let d = Vector3::new(wx, wy, wz) - self.reference;
        let xa = self.tracked(&d);
        if k == 0 {
            self.hist = [xa; 3];
        }
        let [h1, h2, h3] = self.hist;
        let dd = third_difference(xa, h1, h2, h3);
        self.hist = [xa, h1, h2];
        let py = self.y;
        let y = self.trigger(xa);
        self.y = y;
        if self.armed && py <= T::zero() && y > T::zero() {
            self.cross(k, &d, py, y);
        }
        self.since.add(&d, dd);
        self.prev = d;
        let mut event = Event::Quiet;
        if self.active {
            if self.armed {
                if y > self.band {
                    self.armed = false;
                    event = self.boundary(p, k);
                }
            } else if y < -self.band {
                self.armed = true;
            }
        }
        if self.samples >= self.next_event && self.timer(p) {
            event = Event::Lost;
        }
        event
    }

    /// An armed upward zero crossing of the trigger signal (`py ≤ 0 < y`) between samples
    /// `k − 1` and `k` (not yet in the sums).
    #[cold]
    #[inline(never)]
    fn cross(&mut self, k: u64, d: &Vector3<T>, py: T, y: T) {
        self.period.merge(&self.since);
        self.since = Sums::zero();
        let slope = y - py;
        self.pending = Some(Crossing {
            k,
            frac: -py / slope,
            before: self.prev,
            after: *d,
            slope,
            shift: T::zero(),
        });
    }

    /// The trigger fired: the latest crossing is a period boundary.
    #[cold]
    #[inline(never)]
    fn boundary(&mut self, p: &Params<T>, k: u64) -> Event {
        let Some(end) = self.pending.take() else {
            return Event::Quiet;
        };
        let sums = self.period;
        self.period = self.since;
        self.since = Sums::zero();
        let Some(start) = self.start.replace(end) else {
            // the first boundary: what came before is bootstrap material
            self.boot.merge(&sums);
            self.deadline = end.k.saturating_add(p.max_period_samples);
            self.schedule();
            return Event::Quiet;
        };
        let period = close(p, &self.reference, &start, &end, &sums);
        let trusted = self.admit(p, period.as_ref());
        if trusted {
            let (estimate, raw_var, noise) = self.pooled(p);
            self.estimate = Some(estimate);
            self.next_refresh = u64::MAX;
            self.follow(p, &estimate.mean_rate, raw_var, noise, false);
        } else {
            self.distrust(k + 1);
            self.boot.merge(&sums);
        }
        // the next boundary is due one period after this one fired
        self.deadline = (k + 1).saturating_add(match period {
            Some(q) => {
                let limit = (q.length * p.agree).min(p.max_period);
                (to_f64(limit) as u64).saturating_add(1)
            }
            None => p.max_period_samples,
        });
        self.schedule();
        Event::Period { trusted }
    }

    /// Add a closed period to the run (or break it); `true` when the run is trusted.
    fn admit(&mut self, p: &Params<T>, period: Option<&Period<T>>) -> bool {
        let Some(q) = period else {
            self.run = 0;
            return false;
        };
        let (mut lo, mut hi) = (q.length, q.length);
        for i in 0..self.run.min(p.trust - 1) as usize {
            let l = self.ring[(self.head + RING - 1 - i) % RING].length;
            lo = lo.min(l);
            hi = hi.max(l);
        }
        self.run = if hi <= lo * p.agree {
            self.run.saturating_add(1)
        } else {
            1
        };
        self.ring[self.head] = *q;
        self.head = (self.head + 1) % RING;
        self.run >= p.trust
    }

    /// The estimate pooled over the last `trust` periods, the raw rate variance on the
    /// tracked axis (noise included) and the noise variance there, for the trigger.
    fn pooled(&self, p: &Params<T>) -> (VibrationEstimate<T>, T, T) {
        let last = |i: usize| &self.ring[(self.head + RING - 1 - i) % RING];
        let n = p.trust as usize;
        let mut total = T::zero();
        let mut mean = Vector3::zeros();
        let mut noise = T::zero();
        for i in 0..n {
            total += last(i).length;
            mean += last(i).mean * last(i).length;
            noise += last(i).noise * last(i).length;
        }
        let inv = T::one() / total;
        mean *= inv;
        let mut cov = Matrix3::zeros();
        for i in 0..n {
            let q = last(i);
            let dm = q.mean - mean;
            cov += (q.covariance + dm * dm.transpose()) * q.length;
        }
        cov *= inv;
        noise *= inv;
        let raw_var = cov[(self.axis, self.axis)];
        let noise_variance = p.noise_var.unwrap_or(noise);
        for i in 0..3 {
            cov[(i, i)] = (cov[(i, i)] - noise_variance).max(T::zero());
        }
        let two_pi: T = nalgebra::convert(core::f64::consts::TAU);
        let estimate = VibrationEstimate {
            angular_frequency: two_pi * count::<T>(n as u64) * inv / p.dt,
            mean_rate: mean,
            rate_covariance: cov,
            noise_variance,
        };
        (estimate, raw_var, noise)
    }

    /// Centre the trigger and the sums on `mean` (absolute, rad/s), set the band from the
    /// variance `var` on the tracked axis less its noise variance `noise`, and, with
    /// `smoothing` (in the bootstrap; a trusted run keeps its smoothing and so its delay), the
    /// smoothing so that the smoothed noise is a quarter of the band: for an EMA with
    /// coefficient α the noise variance falls by `α / (2 − α)`.
    fn follow(&mut self, p: &Params<T>, mean: &Vector3<T>, var: T, noise: T, smoothing: bool) {
        let delta = mean - self.reference;
        self.recentre(&delta);
        self.set_level(T::zero());
        let fraction: T = nalgebra::convert(SCHMITT_FRACTION);
        self.band = fraction * (var - noise).max(T::zero()).sqrt();
        if !smoothing {
            return;
        }
        let one = T::one();
        let alpha = if noise > T::zero() {
            let four: T = nalgebra::convert(4.0);
            let q = self.band * self.band / (four * four * noise);
            (q + q) / (one + q)
        } else {
            one
        };
        self.set_alpha(alpha.max(p.min_alpha).min(one));
    }

    /// Change the trigger's smoothing; the recorded crossings move by the change of the
    /// EMA's delay `(1 − α) / α` samples (its group delay at low frequency).
    fn set_alpha(&mut self, alpha: T) {
        let one = T::one();
        let lag = |a: T| (one - a) / a;
        let change = lag(alpha) - lag(self.alpha);
        self.alpha = alpha;
        self.shift_crossings(change);
    }

    /// Move the recorded crossings later by `samples` (at most a maximum period in all).
    fn shift_crossings(&mut self, samples: T) {
        let limit: T = count(u64::from(u32::MAX));
        for c in [&mut self.start, &mut self.pending].into_iter().flatten() {
            c.shift = (c.shift + samples).max(-limit).min(limit);
        }
    }

    /// Move the reference by `delta`; every relative quantity is re-expressed, nothing moves.
    fn recentre(&mut self, delta: &Vector3<T>) {
        self.reference += delta;
        self.since.recentre(delta);
        self.period.recentre(delta);
        // while an estimate is trusted the bootstrap sums are dead: losing the estimate
        // clears them before anything reads them ([`Self::distrust`])
        if self.next_refresh != u64::MAX {
            self.boot.recentre(delta);
        }
        self.prev -= delta;
        self.level -= delta[self.axis];
        for h in &mut self.hist {
            *h -= delta[self.axis];
        }
        for c in [&mut self.start, &mut self.pending].into_iter().flatten() {
            c.before -= delta;
            c.after -= delta;
        }
    }

    /// Move the trigger's centre to `level`; the recorded crossings move to where the rate
    /// crossed the new level (by the level change over their slope, at most a maximum
    /// period).
    fn set_level(&mut self, level: T) {
        let change = level - self.level;
        self.level = level;
        self.y -= change;
        let limit: T = count(u64::from(u32::MAX));
        for c in [&mut self.start, &mut self.pending].into_iter().flatten() {
            c.shift = (c.shift + change / c.slope).max(-limit).min(limit);
        }
    }

    /// The estimate is not (or no longer) trusted: restart the bootstrap if it was.
    fn distrust(&mut self, now: u64) {
        if self.next_refresh == u64::MAX {
            self.boot = Sums::zero();
            self.next_refresh = now.saturating_add(FIRST_REFRESH);
        }
        self.estimate = None;
    }

    /// A scheduled event is due; `true` when periodicity was lost.
    #[cold]
    #[inline(never)]
    fn timer(&mut self, p: &Params<T>) -> bool {
        let now = self.samples;
        let mut lost = false;
        if now >= self.deadline {
            // the period that the last boundary opened is void
            lost = true;
            self.start = None;
            self.run = 0;
            self.deadline = u64::MAX;
            self.distrust(now);
        }
        if now >= self.next_refresh {
            self.refresh(p, now);
        }
        self.schedule();
        lost
    }

    /// The bootstrap: axis, centre and band from every sample since it began (module docs).
    fn refresh(&mut self, p: &Params<T>, now: u64) {
        // data that no period can use any more is bootstrap material
        if self.start.is_none() {
            self.boot.merge(&self.period);
            self.period = Sums::zero();
            let stale = self.since.n > p.max_period_samples;
            if self.pending.is_none() || stale {
                self.pending = None;
                self.boot.merge(&self.since);
                self.since = Sums::zero();
            }
        }
        let mut all = self.boot;
        all.merge(&self.period);
        all.merge(&self.since);
        if all.n >= 2 {
            let inv = T::one() / count::<T>(all.n);
            let mean = all.s1 * inv;
            let s2 = all.second() * inv;
            let var = Vector3::from_fn(|i, _| s2[(i, i)] - mean[i] * mean[i]);
            // compared without the noise (taken to be the same on every axis), so that a
            // vibration below the noise still wins over an axis with noise only
            let noise = all.noise();
            let signal = var.map(|v| v - noise);
            let best = signal.imax();
            let ratio: T = nalgebra::convert(AXIS_SWITCH_RATIO);
            if best != self.axis && signal[best] > ratio * signal[self.axis].max(T::zero()) {
                // a new axis: crossings on the old one mean nothing
                self.y = self.prev[best] - self.level;
                self.hist = [self.prev[best]; 3];
                self.axis = best;
                self.start = None;
                self.pending = None;
                self.armed = false;
                self.run = 0;
                self.deadline = u64::MAX;
                self.boot = all;
                self.period = Sums::zero();
                self.since = Sums::zero();
            }
            let axis_var = var[self.axis];
            self.follow(p, &(self.reference + mean), axis_var, noise, true);
            self.active = true;
        }
        if self.boot.n > p.boot_cap {
            self.boot.halve();
        }
        let step = all.n.max(FIRST_REFRESH).min(p.boot_cap / 2);
        self.next_refresh = now.saturating_add(step);
    }

    fn schedule(&mut self) {
        self.next_event = self.deadline.min(self.next_refresh);
    }
}

/// The period between the crossings `start` and `end` with the running sums `sums` of its
/// samples: length and moments by the trapezoid rule over `[t₀, t₁]` (partial intervals at
/// both ends by linear interpolation), or `None` when its length is not admitted.
fn close<T: RealField + Copy>(
    p: &Params<T>,
    reference: &Vector3<T>,
    start: &Crossing<T>,
    end: &Crossing<T>,
    sums: &Sums<T>,
) -> Option<Period<T>> {
    let length = count::<T>(end.k - start.k) + end.frac - start.frac - start.shift;
    if !(length >= p.min_period && length <= p.max_period) {
        return None;
    }
    let half: T = nalgebra::convert(0.5);
    let one = T::one();
    // the trapezoid rule: Σ s_k − (s_first + s_last)/2, plus the partial intervals
    // [t₀, k₀] of length a and [k₁ − 1, t₁] of length b, minus the shifted-out start
    let (a, b) = ((one - start.frac) * half, end.frac * half);
    let (c0, c1) = (start.value(), end.value());
    let (first, last) = (&start.after, &end.before);
    let s1 =
        sums.s1 - (first + last) * half + (c0 + first) * a + (last + c1) * b - c0 * start.shift;
    let o = |v: &Vector3<T>| outer(v, v);
    let s2 = sums.second() - (o(first) + o(last)) * half
        + (o(&c0) + o(first)) * a
        + (o(last) + o(&c1)) * b
        - o(&c0) * start.shift;
    let inv = one / length;
    let mean = s1 * inv;
    Some(Period {
        length,
        mean: reference + mean,
        covariance: s2 * inv - mean * mean.transpose(),
        noise: sums.noise(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn sums_recentre_exactly() {
        let pts = [
            Vector3::new(1.0, 2.0, -1.0),
            Vector3::new(0.5, -0.3, 0.2),
            Vector3::new(-2.0, 0.1, 0.7),
        ];
        let delta = Vector3::new(0.3, -1.0, 2.0);
        let (mut a, mut b) = (Sums::zero(), Sums::zero());
        for p in &pts {
            a.add(p, 0.5);
            b.add(&(p - delta), 0.5);
        }
        a.recentre(&delta);
        assert_eq!(a.n, b.n);
        assert_relative_eq!(a.s1, b.s1, epsilon = 1e-14);
        assert_relative_eq!(a.second(), b.second(), epsilon = 1e-13);
    }
}
