//! What the data leave poorly determined, in words, and which extra motion would help.
//!
//! Each remedy is tried, not guessed: a candidate motion (turning at 10 rad/s about a body
//! axis, accelerating the turn at 100 rad/s² about it, or six more poses at rest with
//! gravity along ±x, ±y, ±z) adds the information of ten seconds of it (one second per
//! pose) to the log's, and a candidate counts when it shrinks the σ in question by at
//! least half (`docs/calibration.md` §6).

use super::covariance::covariance;
use super::forward::{Nuisance, accel_terms, centripetal_matrix, gyro_predicted};
use super::normal::{sample_information, window_information};
use super::params::{PER_ACCEL, PER_GYRO, Params};
use super::problem::Problem;
use super::report::{Finding, HeldDirection};
use super::rest::median_interval;
use super::subspace::{Split, Tolerances, gauge_basis, scaled_information, split};
use faer::Mat;
use nalgebra::Vector3;

/// Rate of the turning candidates (rad/s).
const TURN_RATE: f64 = 10.0;
/// Angular acceleration of the accelerating candidates (rad/s²).
const TURN_ACCELERATION: f64 = 100.0;
/// Seconds of each moving candidate.
const DOSE: f64 = 10.0;
/// σ below this fraction of its tolerance needs no remedy.
const WELL_DETERMINED: f64 = 0.1;

struct Candidate {
    words: String,
    info: Mat<f64>,
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// The candidate motions and the information each would add.
fn candidates(p: &Params, pr: &Problem) -> Vec<Candidate> {
    let per_second = 1.0 / median_interval(pr.log);
    let gravity = pr.gravity * Vector3::z();
    let mut out = Vec::new();
    for (a, name) in AXES.iter().enumerate() {
        let e = Vector3::ith(a, 1.0);
        for (words, w, wd) in [
            (
                format!("turn the array faster about {name}"),
                e * TURN_RATE,
                Vector3::zeros(),
            ),
            (
                format!("accelerate its turns about {name} harder"),
                Vector3::zeros(),
                e * TURN_ACCELERATION,
            ),
        ] {
            let mut x = Nuisance::zeros();
            x.fixed_rows_mut::<3>(0).copy_from(&gravity);
            x.fixed_rows_mut::<3>(3).copy_from(&wd);
            x.fixed_rows_mut::<3>(6).copy_from(&w);
            let wm = centripetal_matrix(&w);
            let accel: Vec<f64> = (0..p.accels())
                .map(|i| accel_terms(p, i, &x, &wm).predicted)
                .collect();
            let gyro: Vec<f64> = (0..3 * p.gyros())
                .map(|ch| gyro_predicted(p, ch / 3, ch % 3, &w))
                .collect();
            let info =
                sample_information(p, pr, &accel, &gyro, &x) * faer::Scale(DOSE * per_second);
            out.push(Candidate { words, info });
        }
    }
    let count = per_second.round().max(2.0) as usize;
    let mut info = Mat::<f64>::zeros(p.dim(), p.dim());
    for a in 0..3 {
        for sign in [1.0, -1.0] {
            info += window_information(p, pr, &(Vector3::ith(a, sign) * pr.gravity), count);
        }
    }
    out.push(Candidate {
        words: "hold it still in more orientations (gravity along ±x, ±y and ±z)".into(),
        info,
    });
    out
}

/// Names of sensors, shortened past eight.
fn sensor_list(prefix: char, idx: &[usize]) -> String {
    let names: Vec<String> = idx.iter().map(|i| format!("{prefix}{}", i + 1)).collect();
    if names.len() <= 8 {
        names.join(", ")
    } else {
        format!("{}, … ({} sensors)", names[..6].join(", "), names.len())
    }
}

fn direction_words(v: &Vector3<f64>) -> String {
    let u = v.normalize();
    let (a, m) = u.iamax_full();
    if u[(a, m)].abs() > 0.95 {
        AXES[a].to_string()
    } else {
        format!("({:.2}, {:.2}, {:.2})", u.x, u.y, u.z)
    }
}

/// Describe a direction of θ (tolerance units, flat) in words.
fn describe(p: &Params, v: &[f64], units: &[f64]) -> String {
    let n = p.accels();
    let kind_energy = |range: &dyn Fn(usize) -> bool| -> f64 {
        (0..v.len())
            .filter(|&a| range(a))
            .map(|a| v[a] * v[a])
            .sum()
    };
    let in_accel =
        |a: usize, lo: usize, hi: usize| a < PER_ACCEL * n && (lo..hi).contains(&(a % PER_ACCEL));
    let in_gyro = |a: usize, lo: usize, hi: usize| {
        a >= PER_ACCEL * n && (lo..hi).contains(&((a - PER_ACCEL * n) % PER_GYRO))
    };
    let kinds: [(&str, f64); 5] = [
        ("positions", kind_energy(&|a| in_accel(a, 4, 7))),
        ("gains and axes", kind_energy(&|a| in_accel(a, 0, 3))),
        ("biases", kind_energy(&|a| in_accel(a, 3, 4))),
        ("gyro gains", kind_energy(&|a| in_gyro(a, 0, 9))),
        ("gyro biases", kind_energy(&|a| in_gyro(a, 9, 12))),
    ];
    let total: f64 = kinds.iter().map(|k| k.1).sum();
    let (main, energy) = kinds
        .iter()
        .fold(("", 0.0), |m, k| if k.1 > m.1 { (k.0, k.1) } else { m });
    let share = (100.0 * energy / total).round();
    if main == "positions" {
        let shifts: Vec<Vector3<f64>> = (0..n)
            .map(|i| {
                let o = Params::accel_base(i) + 4;
                Vector3::new(
                    v[o] * units[o],
                    v[o + 1] * units[o + 1],
                    v[o + 2] * units[o + 2],
                )
            })
            .collect();
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| {
            shifts[b]
                .norm_squared()
                .total_cmp(&shifts[a].norm_squared())
        });
        let all: f64 = shifts.iter().map(|s| s.norm_squared()).sum();
        let mut kept = Vec::new();
        let mut acc = 0.0;
        for &i in &order {
            if acc >= 0.9 * all {
                break;
            }
            acc += shifts[i].norm_squared();
            kept.push(i);
        }
        kept.sort_unstable();
        let mean = kept.iter().fold(Vector3::zeros(), |m, &i| m + shifts[i]) / kept.len() as f64;
        let spread: f64 = kept
            .iter()
            .map(|&i| (shifts[i] - mean).norm_squared())
            .sum();
        let own: f64 = kept.iter().map(|&i| shifts[i].norm_squared()).sum();
        if spread <= 0.1 * own {
            format!(
                "a common shift of the positions of {} along {} ({share} % of the direction)",
                sensor_list('a', &kept),
                direction_words(&mean)
            )
        } else {
            format!(
                "the positions of {} ({share} % of the direction)",
                sensor_list('a', &kept)
            )
        }
    } else {
        format!("mostly {main} ({share} % of the direction)")
    }
}

/// Sensors whose axes lie on one line (within 10°), in clusters of at least two.
fn axis_clusters(p: &Params) -> Vec<Vec<usize>> {
    let cos = (10.0f64).to_radians().cos();
    let mut out: Vec<Vec<usize>> = Vec::new();
    for i in 0..p.accels() {
        let u = p.k[i].normalize();
        match out
            .iter_mut()
            .find(|c| p.k[c[0]].normalize().dot(&u).abs() >= cos)
        {
            Some(c) => c.push(i),
            None => out.push(vec![i]),
        }
    }
    out.retain(|c| c.len() >= 2);
    out
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `Sv` for a flat vector.
fn apply(s: &Mat<f64>, v: &[f64]) -> Vec<f64> {
    (0..s.nrows())
        .map(|r| (0..s.ncols()).map(|c| s[(r, c)] * v[c]).sum())
        .collect()
}

/// A held direction found, before its remedy: the direction (scaled units), its words and
/// its σ in SI units.
struct Found {
    direction: Vec<f64>,
    words: Option<String>,
    sigma: f64,
}

/// `v` less its projection on each of the orthonormal `basis` vectors.
fn orthogonal_part(v: &[f64], basis: &[Vec<f64>]) -> Vec<f64> {
    let mut w = v.to_vec();
    for b in basis {
        let d = dot(b, &w);
        w.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
    }
    w
}

/// `v` projected on the span of the orthonormal `basis` vectors.
fn projection(v: &[f64], basis: &[Vec<f64>]) -> Vec<f64> {
    let mut out = vec![0.0; v.len()];
    for h in basis {
        let d = dot(h, v);
        out.iter_mut().zip(h).for_each(|(o, x)| *o += d * x);
    }
    out
}

/// The common shifts of one axis cluster along x, y or z that lie mostly in the held space
/// (`held`, orthonormal) and are independent of those named before: each with its words and
/// the σ it would have alone (`sd`: the information in scaled units). Also returns the
/// orthonormal basis of what was named.
fn named_cluster_shifts(
    p: &Params,
    sp: &Split,
    held: &[Vec<f64>],
    sd: &Mat<f64>,
) -> (Vec<Found>, Vec<Vec<f64>>) {
    let dim = sp.held.nrows();
    let gauges = gauge_basis(p);
    let gauges = Mat::from_fn(dim, gauges.ncols(), |r, c| gauges[(r, c)] / sp.units[r])
        .qr()
        .compute_thin_Q();
    let gauges: Vec<Vec<f64>> = (0..gauges.ncols())
        .map(|c| (0..dim).map(|r| gauges[(r, c)]).collect())
        .collect();
    let (mut named, mut basis) = (Vec::new(), Vec::<Vec<f64>>::new());
    for cluster in axis_clusters(p) {
        let (axis, _) = p.k[cluster[0]].normalize().iamax_full();
        for (a, name) in AXES.iter().enumerate() {
            let mut v = vec![0.0; dim];
            for &i in &cluster {
                let o = Params::accel_base(i) + 4 + a;
                v[o] = 1.0 / sp.units[o];
            }
            let h = projection(&v, held);
            let vg = orthogonal_part(&v, &gauges);
            let norm2 = dot(&vg, &vg);
            if dot(&h, &h) < 0.8 * norm2 {
                continue;
            }
            let w = orthogonal_part(&h, &basis);
            let wn = dot(&w, &w).sqrt();
            if wn < 0.3 * norm2.sqrt() || basis.len() >= held.len() {
                continue;
            }
            basis.push(w.iter().map(|x| x / wn).collect());
            // σ of the shift (m) if it alone were free: 1/√(vᵀ S v) with v per metre
            let sigma_m = 1.0 / dot(&v, &apply(sd, &v)).max(1e-300).sqrt();
            let words = format!(
                "a common shift along {name} of the sensors sensing along ±{} ({}), relative to \
                 the others: σ at least {:.2} mm",
                AXES[axis],
                sensor_list('a', &cluster),
                sigma_m * 1e3
            );
            named.push(Found {
                direction: h,
                words: Some(words),
                sigma: sigma_m / sp.units[Params::accel_base(cluster[0]) + 4],
            });
        }
    }
    (named, basis)
}

/// What the named directions leave of the held space, by its own eigen-directions.
fn remaining_directions(sp: &Split, held: &[Vec<f64>], named: &[Vec<f64>]) -> Vec<Found> {
    let mut rest = Vec::new();
    for (c, h) in held.iter().enumerate() {
        let w = orthogonal_part(h, named);
        let wn = dot(&w, &w).sqrt();
        if wn > 0.5 && named.len() + rest.len() < held.len() {
            rest.push(Found {
                direction: w.iter().map(|x| x / wn).collect(),
                words: None,
                sigma: 1.0 / sp.held_info[c].max(1e-300).sqrt(),
            });
        }
    }
    rest
}

/// The candidate motions that would determine direction `h` (information at least 1 in
/// scaled units, from `sd` plus the candidate's), in words, and whether any would.
fn remedy(h: &[f64], sd: &Mat<f64>, cands: &[Candidate], scaled: &[Mat<f64>]) -> (String, bool) {
    let n2 = dot(h, h);
    let base = dot(h, &apply(sd, h)) / n2;
    let helps: Vec<&str> = cands
        .iter()
        .zip(scaled)
        .filter(|(_, sc)| base + dot(h, &apply(sc, h)) / n2 >= 1.0)
        .map(|(cand, _)| cand.words.as_str())
        .collect();
    if helps.is_empty() {
        (
            "no motion tried determines it (turning or accelerating about x, y or z, or \
             more poses at rest): the specific force absorbs it; a reference for it (a \
             measured position, or sensors pointing other ways) would"
                .into(),
            false,
        )
    } else {
        (helps.join("; or "), true)
    }
}

/// The held directions of `sp`, described, with the candidate motions that would
/// determine them. A shift common to the sensors whose axes are parallel is named as such
/// when the held directions contain it (the specific force absorbs it: those sensors see
/// it only through their small misalignments); what remains is described by its largest
/// parts.
pub(crate) fn describe_held(
    p: &Params,
    pr: &Problem,
    s: &Mat<f64>,
    sp: &Split,
) -> Vec<HeldDirection> {
    let (dim, nh) = (sp.held.nrows(), sp.held.ncols());
    if nh == 0 {
        return Vec::new();
    }
    let sd = scaled_information(s, &sp.units);
    let held: Vec<Vec<f64>> = (0..nh)
        .map(|c| (0..dim).map(|r| sp.held[(r, c)]).collect())
        .collect();
    let (mut found, basis) = named_cluster_shifts(p, sp, &held, &sd);
    found.extend(remaining_directions(sp, &held, &basis));
    let cands = candidates(p, pr);
    let scaled: Vec<Mat<f64>> = cands
        .iter()
        .map(|c| scaled_information(&c.info, &sp.units))
        .collect();
    found
        .into_iter()
        .map(|f| {
            let (remedy, motion_would_fix) = remedy(&f.direction, &sd, &cands, &scaled);
            HeldDirection {
                sigma: f.sigma,
                description: f
                    .words
                    .unwrap_or_else(|| describe(p, &f.direction, &sp.units)),
                remedy,
                motion_would_fix,
            }
        })
        .collect()
}

/// The σ of every parameter of a kind from a covariance, each with its sensor's name.
type Sigmas = Box<dyn Fn(&Mat<f64>) -> Vec<(f64, String)>>;

/// One kind of parameter: its name, tolerance, display unit (name, factor from SI) and
/// its σ's.
struct Kind {
    what: String,
    tolerance: f64,
    unit: (&'static str, f64),
    sigma: Sigmas,
}

fn kinds(p: &Params, tol: &Tolerances) -> Vec<Kind> {
    let n = p.accels();
    let mut out = Vec::new();
    for (a, name) in AXES.iter().enumerate() {
        out.push(Kind {
            what: format!("positions along {name}"),
            tolerance: tol.position,
            unit: (" mm", 1e3),
            sigma: Box::new(move |cov: &Mat<f64>| {
                (0..n)
                    .map(|i| {
                        let o = Params::accel_base(i) + 4 + a;
                        (cov[(o, o)].max(0.0).sqrt(), format!("a{}", i + 1))
                    })
                    .collect()
            }),
        });
    }
    let k = p.k.clone();
    out.push(Kind {
        what: "sensing axes and scales".into(),
        tolerance: tol.gain,
        unit: (" mrad", 1e3),
        sigma: Box::new(move |cov: &Mat<f64>| {
            (0..n)
                .map(|i| {
                    let o = Params::accel_base(i);
                    let tr: f64 =
                        (0..3).map(|c| cov[(o + c, o + c)]).sum::<f64>() / k[i].norm_squared();
                    (tr.max(0.0).sqrt(), format!("a{}", i + 1))
                })
                .collect()
        }),
    });
    out.push(Kind {
        what: "biases".into(),
        tolerance: tol.bias,
        unit: (" m/s²", 1.0),
        sigma: Box::new(move |cov: &Mat<f64>| {
            (0..n)
                .map(|i| {
                    let o = Params::accel_base(i) + 3;
                    (cov[(o, o)].max(0.0).sqrt(), format!("a{}", i + 1))
                })
                .collect()
        }),
    });
    let m = p.gyros();
    if m > 0 {
        for (lo, hi, what, t, unit) in [
            (0, 9, "gyro gains", tol.gyro_gain, ("", 1.0)),
            (9, 12, "gyro biases", tol.gyro_bias, (" rad/s", 1.0)),
        ] {
            out.push(Kind {
                what: what.into(),
                tolerance: t,
                unit,
                sigma: Box::new(move |cov: &Mat<f64>| {
                    (0..m)
                        .flat_map(|j| {
                            (lo..hi).map(move |q| {
                                let o = Params::gyro_base(n, j) + q;
                                (cov[(o, o)].max(0.0).sqrt(), format!("g{}", j + 1))
                            })
                        })
                        .collect()
                }),
            });
        }
    }
    out
}

fn worst(list: Vec<(f64, String)>) -> (f64, String) {
    list.into_iter()
        .fold((0.0, String::new()), |m, x| if x.0 > m.0 { x } else { m })
}

/// Shrinking a σ by this fraction makes a candidate worth naming.
const WORTH: f64 = 0.2;

/// The largest σ of every kind of parameter, and for those above a tenth of their
/// tolerance the candidate motions that would shrink it by a fifth or more, best first,
/// with what the best one would make of it.
pub(crate) fn findings(
    p: &Params,
    pr: &Problem,
    s: &Mat<f64>,
    conditions: &Mat<f64>,
    cov: &Mat<f64>,
    tol: &Tolerances,
) -> Vec<Finding> {
    let ks = kinds(p, tol);
    let base: Vec<(f64, String)> = ks.iter().map(|k| worst((k.sigma)(cov))).collect();
    let needs: Vec<bool> = ks
        .iter()
        .zip(&base)
        .map(|(k, b)| b.0 / k.tolerance > WELL_DETERMINED)
        .collect();
    let mut tried: Vec<Vec<(f64, String)>> = vec![Vec::new(); ks.len()];
    if needs.iter().any(|&x| x) {
        for cand in candidates(p, pr) {
            let mut with = s.clone();
            with += &cand.info;
            let Some(sp2) = split(p, &with, tol) else {
                continue;
            };
            let Some(c2) = covariance(p, &with, &sp2, conditions, 0.0) else {
                continue;
            };
            for (q, k) in ks.iter().enumerate() {
                let after = worst((k.sigma)(&c2)).0;
                if needs[q] && after <= (1.0 - WORTH) * base[q].0 {
                    tried[q].push((after, cand.words.clone()));
                }
            }
        }
    }
    ks.iter()
        .zip(base)
        .zip(tried)
        .map(|((k, (sigma, sensor)), mut t)| {
            t.sort_by(|a, b| a.0.total_cmp(&b.0));
            let remedy = match t.first() {
                None => String::new(),
                Some((best, _)) => format!(
                    "{} (the first: σ {:.3}{u} → {:.3}{u})",
                    t.iter()
                        .map(|x| x.1.as_str())
                        .collect::<Vec<_>>()
                        .join("; or "),
                    sigma * k.unit.1,
                    best * k.unit.1,
                    u = k.unit.0
                ),
            };
            Finding {
                what: k.what.clone(),
                worst_sigma: sigma,
                worst_sensor: sensor,
                relative: sigma / k.tolerance,
                remedy,
            }
        })
        .collect()
}
