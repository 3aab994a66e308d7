//! The sufficient statistics of `leverarm montecarlo` ([`Moments`]): the trial count and the
//! exact sums ([`ExactSum`]) of the errors' deviations `d = e − e₀` from the noise-free error
//! `e₀` and of their products `dᵢ dⱼ` (i ≤ j). Exact sums do not depend on the order of the
//! trials, so a run, its threads and its shards (`docs/scale-out.md`) all end on the same
//! state; [`MomentsText`] is that state in a partial result.

use crate::CliError;
use leverarm::sim::ExactSum;
use serde::{Deserialize, Serialize};

/// Count, sums and sums of products of the deviations of `dimension` errors.
#[derive(Debug, Clone, PartialEq)]
pub struct Moments {
    /// Trials added.
    pub count: u64,
    /// Trials whose fused iteration did not converge.
    pub unconverged: u64,
    /// `Σ dᵢ`.
    pub sums: Vec<ExactSum>,
    /// `Σ dᵢ dⱼ` for i ≤ j, row by row of the upper triangle.
    pub products: Vec<ExactSum>,
}

/// The index of `(i, j)`, i ≤ j, in the upper triangle of a `d × d` matrix, row by row.
pub fn upper(d: usize, i: usize, j: usize) -> usize {
    let (i, j) = if i <= j { (i, j) } else { (j, i) };
    i * d - i * (i + 1) / 2 + j
}

impl Moments {
    /// No trials, of `dimension` errors.
    pub fn new(dimension: usize) -> Self {
        Self {
            count: 0,
            unconverged: 0,
            sums: vec![ExactSum::default(); dimension],
            products: vec![ExactSum::default(); dimension * (dimension + 1) / 2],
        }
    }

    /// The number of errors.
    pub fn dimension(&self) -> usize {
        self.sums.len()
    }

    /// Add one trial's deviations `d` (finite; as many as the dimension).
    pub fn add(&mut self, d: &[f64], converged: bool) {
        let n = self.dimension();
        self.count += 1;
        self.unconverged += u64::from(!converged);
        for i in 0..n {
            self.sums[i].add(d[i]);
            for j in i..n {
                self.products[upper(n, i, j)].add(d[i] * d[j]);
            }
        }
    }

    /// Add every trial of `other` (of the same dimension).
    pub fn merge(mut self, other: Self) -> Self {
        self.count += other.count;
        self.unconverged += other.unconverged;
        for (a, b) in self.sums.iter_mut().zip(&other.sums) {
            a.merge(b);
        }
        for (a, b) in self.products.iter_mut().zip(&other.products) {
            a.merge(b);
        }
        self
    }
}

/// [`Moments`] as text in a partial result: each exact sum in [`ExactSum`]'s hexadecimal
/// form.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MomentsText {
    /// Trials.
    pub count: u64,
    /// Trials whose fused iteration did not converge.
    pub unconverged: u64,
    /// `Σ dᵢ`.
    pub sums: Vec<String>,
    /// `Σ dᵢ dⱼ`, i ≤ j.
    pub products: Vec<String>,
}

impl From<&Moments> for MomentsText {
    fn from(m: &Moments) -> Self {
        Self {
            count: m.count,
            unconverged: m.unconverged,
            sums: m.sums.iter().map(ToString::to_string).collect(),
            products: m.products.iter().map(ToString::to_string).collect(),
        }
    }
}

impl MomentsText {
    /// The moments, checked: `dimension` sums, as many products, valid numbers.
    ///
    /// # Errors
    /// [`CliError::compute`] naming `file` and what is wrong.
    pub fn moments(&self, dimension: usize, file: &str) -> Result<Moments, CliError> {
        let bad = |what: String| CliError::compute(format!("merge: `{file}`: {what}"));
        let mut m = Moments::new(dimension);
        if self.sums.len() != m.sums.len() || self.products.len() != m.products.len() {
            return Err(bad(format!(
                "expected {} sums and {} products, found {} and {}",
                m.sums.len(),
                m.products.len(),
                self.sums.len(),
                self.products.len()
            )));
        }
        if self.unconverged > self.count {
            return Err(bad("more unconverged trials than trials".to_owned()));
        }
        let parse = |texts: &[String], out: &mut [ExactSum], what: &str| {
            for (k, (t, o)) in texts.iter().zip(out).enumerate() {
                *o = t.parse().map_err(|e| bad(format!("{what}[{k}]: {e}")))?;
            }
            Ok::<(), CliError>(())
        };
        parse(&self.sums, &mut m.sums, "sums")?;
        parse(&self.products, &mut m.products, "products")?;
        m.count = self.count;
        m.unconverged = self.unconverged;
        Ok(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn upper_triangle_is_dense_and_symmetric() {
        for d in [3, 6, 9] {
            let mut seen = vec![false; d * (d + 1) / 2];
            for i in 0..d {
                for j in i..d {
                    assert!(!seen[upper(d, i, j)]);
                    seen[upper(d, i, j)] = true;
                    assert_eq!(upper(d, i, j), upper(d, j, i));
                }
            }
            assert!(seen.iter().all(|&s| s));
        }
    }

    #[test]
    fn text_round_trips_and_is_checked() {
        let mut m = Moments::new(3);
        m.add(&[0.1, -2.0, 3e-7], true);
        m.add(&[0.5, 1.0, -1e-7], false);
        let t = MomentsText::from(&m);
        assert_eq!(t.moments(3, "p").unwrap(), m);
        assert!(t.moments(6, "p").is_err());
        let mut broken = t.clone();
        broken.sums[1] = "xyz".to_owned();
        let e = broken.moments(3, "p").unwrap_err().to_string();
        assert!(e.contains("`p`: sums[1]"), "{e}");
        let halves = Moments::new(3).merge(m.clone());
        assert_eq!(halves, m);
    }
}
