//! Simulated re-identification embeddings with a controlled separability.
//!
//! Each person has a fixed random unit identity vector `mu` in `D`
//! dimensions; a box of that person carries `mu + n`, with `n` Gaussian of
//! expected length `1 / S` (`S`: the separability, the ratio of signal to
//! noise length). `S = 0` gives pure noise: embeddings that carry no
//! information about who is in the box. False boxes carry noise of the same
//! length as a true box's embedding. Every draw comes from random streams
//! of their own, so switching embeddings on leaves the boxes unchanged.

use super::rng::Rng;

/// Stream numbers of the embedding draws (far from the scene's and the
/// cameras' streams, which count from 0).
const IDENTITY_STREAM: u64 = 1 << 42;
const NOISE_STREAM: u64 = 1 << 43;

/// The identity vectors of a scene.
#[derive(Debug, Clone, Default)]
pub struct Identities {
    /// One unit vector per person, by id - 1; empty: no embeddings.
    vectors: Vec<Vec<f32>>,
    /// Std of each noise component.
    noise: f64,
    /// Whether boxes carry their person's identity (separability above 0).
    signal: bool,
}

impl Identities {
    /// `people` identities of `dim` components with separability `s` (see
    /// the module documentation); `dim` 0: no embeddings.
    pub fn new(seed: u64, people: usize, dim: usize, s: f64) -> Identities {
        if dim == 0 {
            return Identities::default();
        }
        let mut rng = Rng::stream(seed, IDENTITY_STREAM);
        let vectors = (0..people).map(|_| random_unit(&mut rng, dim)).collect();
        // |n| ~ sqrt(dim) * std: length 1 / s; s = 0 is noise of length 1
        // around a zero signal (see `embedding`).
        let noise = if s > 0.0 {
            1.0 / (s * (dim as f64).sqrt())
        } else {
            1.0 / (dim as f64).sqrt()
        };
        Identities {
            vectors,
            noise,
            signal: s > 0.0,
        }
    }

    /// The random stream of camera `camera`'s embedding noise.
    pub fn noise_rng(seed: u64, camera: usize) -> Rng {
        Rng::stream(seed, NOISE_STREAM + camera as u64)
    }

    /// The embedding of a box of person `id` (`None`: a false box); empty
    /// without embeddings.
    pub fn embedding(&self, id: Option<u64>, rng: &mut Rng) -> Vec<f32> {
        let Some(first) = self.vectors.first() else {
            return Vec::new();
        };
        let dim = first.len();
        let mu = id
            .filter(|_| self.signal)
            .and_then(|id| self.vectors.get((id as usize).checked_sub(1)?));
        let std = if id.is_some() {
            self.noise
        } else {
            self.noise.max(1.0 / (dim as f64).sqrt())
        };
        (0..dim)
            .map(|k| (mu.map_or(0.0, |m| m[k] as f64) + rng.gauss(0.0, std)) as f32)
            .collect()
    }
}

fn random_unit(rng: &mut Rng, dim: usize) -> Vec<f32> {
    let v: Vec<f64> = (0..dim).map(|_| rng.normal()).collect();
    let norm = v
        .iter()
        .map(|x| x * x)
        .sum::<f64>()
        .sqrt()
        .max(f64::MIN_POSITIVE);
    v.iter().map(|x| (x / norm) as f32).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cos(a: &[f32], b: &[f32]) -> f64 {
        let dot: f64 = a.iter().zip(b).map(|(x, y)| (x * y) as f64).sum();
        let n = |v: &[f32]| v.iter().map(|x| (x * x) as f64).sum::<f64>().sqrt();
        dot / (n(a) * n(b))
    }

    /// Mean cosine similarity of same-person and different-person pairs.
    fn similarities(s: f64) -> (f64, f64) {
        let ids = Identities::new(7, 5, 64, s);
        let mut rng = Identities::noise_rng(7, 0);
        let e: Vec<(u64, Vec<f32>)> = (0..200)
            .map(|k| {
                let id = 1 + k % 5;
                (id, ids.embedding(Some(id), &mut rng))
            })
            .collect();
        let (mut same, mut diff) = (Vec::new(), Vec::new());
        for (i, a) in e.iter().enumerate() {
            for b in &e[i + 1..] {
                let c = cos(&a.1, &b.1);
                if a.0 == b.0 {
                    same.push(c)
                } else {
                    diff.push(c)
                }
            }
        }
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        (mean(&same), mean(&diff))
    }

    #[test]
    fn separability_controls_how_far_apart_people_are() {
        let (s0, d0) = similarities(0.0);
        assert!((s0 - d0).abs() < 0.02, "no information: {s0} vs {d0}");
        let (s1, d1) = similarities(1.0);
        let (s3, d3) = similarities(3.0);
        assert!(s1 - d1 > 0.3 && s3 - d3 > s1 - d1, "{s1} {d1} {s3} {d3}");
        // S = 1: signal and noise of equal length, cos ~ 1/2 for one person.
        assert!((s1 - 0.5).abs() < 0.1, "{s1}");
    }

    #[test]
    fn no_embeddings_without_a_dimension() {
        let ids = Identities::new(1, 3, 0, 2.0);
        assert!(ids.embedding(Some(1), &mut Rng::new(1)).is_empty());
        let ids = Identities::new(1, 3, 8, 2.0);
        assert_eq!(ids.embedding(None, &mut Rng::new(1)).len(), 8);
    }
}
