//! TEMPORARY greedy stand-in until the JV solver lands.
/// Greedy assignment (temporary).
pub fn solve(cost: &[f64], rows: usize, cols: usize) -> Vec<Option<usize>> {
    let mut idx: Vec<usize> = (0..rows * cols).filter(|&k| cost[k].is_finite()).collect();
    idx.sort_by(|&a, &b| cost[a].total_cmp(&cost[b]));
    let mut r = vec![None; rows];
    let mut used = vec![false; cols];
    for k in idx {
        let (i, j) = (k / cols, k % cols);
        if r[i].is_none() && !used[j] {
            r[i] = Some(j);
            used[j] = true;
        }
    }
    r
}
