//! A body that keeps its size: each person's ellipsoid half-axes, the
//! median over the whole track, as a soft constraint on every frame's
//! shape.
//!
//! The filter lets the log half-axes walk (`tracker.shape_noise`) so that
//! it follows a person who crouches, jumps or falls within a frame or two;
//! the smoother, with the same model, still follows each frame's boxes
//! closely, so a walking person's smoothed box breathes with the noise of
//! the boxes. Over a whole track the person's size is known: every frame's
//! smoothed shape is fused with the track's median shape as a measurement
//! of spread `size_std` (log units, per axis) — how much a walking
//! person's extent truly changes with arms and gait — except where the
//! two disagree beyond chance (a fall, a crouch: the frame's own shape is
//! kept).

use crate::numeric::linalg::spd_solve;
use crate::numeric::median;
use crate::tracker::state::{Gaussian, KinVector, KIN_DIM, SHAPE};
use nalgebra::{Matrix3, SMatrix, Vector3};

/// The squared Mahalanobis distance (3 degrees of freedom, 99 %) beyond
/// which a frame's shape is a real change of posture, not noise.
pub const POSTURE_GATE: f64 = 11.34;

/// The median log half-axes of `shapes` (per axis); `None` when empty.
pub fn median_shape<'a>(
    shapes: impl Iterator<Item = &'a Gaussian<KIN_DIM>>,
) -> Option<Vector3<f64>> {
    let mut axes: [Vec<f64>; 3] = Default::default();
    for g in shapes {
        for (a, v) in axes.iter_mut().enumerate() {
            v.push(g.mean[SHAPE + a]);
        }
    }
    if axes[0].is_empty() {
        return None;
    }
    Some(Vector3::from_fn(|a, _| median(&mut axes[a])))
}

/// `kin` fused with the person's `median` shape as a measurement of the
/// log half-axes with std `size_std` (a linear Kalman update of the whole
/// kinematic block, so that the centre height follows through its
/// correlation with the half-height); `kin` itself beyond the
/// [`POSTURE_GATE`].
pub fn keep_size(
    kin: &Gaussian<KIN_DIM>,
    median: &Vector3<f64>,
    size_std: f64,
) -> Gaussian<KIN_DIM> {
    let r = Matrix3::identity() * (size_std * size_std);
    let p_xs: SMatrix<f64, KIN_DIM, 3> = kin.cov.fixed_view::<KIN_DIM, 3>(0, SHAPE).into_owned();
    let s = p_xs.fixed_view::<3, 3>(SHAPE, 0).into_owned() + r;
    let nu = median - kin.mean.fixed_rows::<3>(SHAPE);
    let Some(s_inv_nu) = spd_solve(&s, &nu) else {
        return kin.clone();
    };
    if nu.dot(&s_inv_nu) > POSTURE_GATE {
        return kin.clone();
    }
    let Some(gain_t) = spd_solve(&s, &p_xs.transpose()) else {
        return kin.clone();
    };
    let mean: KinVector = kin.mean + p_xs * s_inv_nu;
    let cov = kin.cov - p_xs * gain_t;
    Gaussian {
        mean,
        cov: (cov + cov.transpose()) * 0.5,
    }
}

/// Makes the footprint of the half-axes `half` (x, y, z) square: both
/// horizontal half-axes become their geometric mean (the mean of the log
/// half-axes the tracker tracks), which keeps the footprint's area.
///
/// A box is axis-aligned in the world, and a person's heading has no
/// preferred world axis, so the extents along x and y measure the same
/// thing; the tracker's boxes differ between the two through the cameras'
/// geometry, not the person (CMC1: 0.53 and 0.33 m on average, for every
/// person, whichever way they walk).
pub fn square_footprint(half: &mut [f64; 3]) {
    // Not sqrt(a b): the product of two accepted half-axes can overflow.
    let side = half[0].sqrt() * half[1].sqrt();
    (half[0], half[1]) = (side, side);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracker::state::{KinMatrix, CENTRE};

    fn kin(log_z: f64) -> Gaussian<KIN_DIM> {
        let mut mean = KinVector::zeros();
        mean[SHAPE + 2] = log_z;
        mean[CENTRE + 2] = log_z.exp();
        let mut cov = KinMatrix::identity() * 0.01;
        // The centre height moves with the half-height (floor contact).
        cov[(CENTRE + 2, SHAPE + 2)] = 0.008;
        cov[(SHAPE + 2, CENTRE + 2)] = 0.008;
        Gaussian { mean, cov }
    }

    #[test]
    fn a_square_footprint_keeps_the_area_and_the_height() {
        let mut h = [0.5, 0.32, 0.9];
        square_footprint(&mut h);
        assert!((h[0] - 0.4).abs() < 1e-12 && h[0] == h[1], "{h:?}");
        assert_eq!(h[2], 0.9);
        let mut huge = [1e300, 1e300, 1e300];
        square_footprint(&mut huge);
        assert!(huge.iter().all(|v| v.is_finite()), "{huge:?}");
    }

    #[test]
    fn a_noisy_frame_is_pulled_towards_the_persons_size_and_a_fall_is_not() {
        let frames = [kin(-0.16), kin(-0.1), kin(-0.14), kin(-0.3), kin(-0.12)];
        let m = median_shape(frames.iter()).unwrap();
        assert!((m.z - -0.14).abs() < 1e-12);
        // 0.1 above the median, within the spreads: pulled half-way (equal
        // variances), and the centre comes down with it.
        let g = keep_size(&kin(-0.04), &m, 0.1);
        assert!(
            (g.mean[SHAPE + 2] - -0.09).abs() < 1e-9,
            "{}",
            g.mean[SHAPE + 2]
        );
        assert!(g.mean[CENTRE + 2] < kin(-0.04).mean[CENTRE + 2]);
        assert!(g.cov[(SHAPE + 2, SHAPE + 2)] < 0.01);
        // Far below (a fall): kept as it is.
        let fallen = kin(-1.0);
        assert_eq!(keep_size(&fallen, &m, 0.1), fallen);
        assert_eq!(median_shape([].iter()), None);
    }
}
