//! Numeric kernels with no knowledge of tracking: the rectangular
//! assignment solver, small fixed-size linear algebra, batched elementary
//! functions, the run-time choice of vector instructions, and floats
//! rounded for data files.

pub mod decimal;
pub mod elementary;
pub mod hash;
pub mod lap;
pub mod linalg;
pub mod rng;
pub mod simd;

/// Median of the values (NaN for none); reorders `v` (a selection, not a
/// sort: the lower middle's order statistic, and for an even count the
/// largest value below it).
pub fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let n = v.len();
    let (below, &mut middle, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    if n % 2 == 1 {
        middle
    } else {
        let lower = below
            .iter()
            .copied()
            .max_by(f64::total_cmp)
            .unwrap_or(middle);
        0.5 * (lower + middle)
    }
}

#[cfg(test)]
mod tests {
    use super::median;

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&mut []).is_nan());
    }
}
