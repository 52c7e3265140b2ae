//! Rectangular linear assignment (shortest augmenting path Jonker-Volgenant).
//!
//! This module owns the one assignment solver of the crate: the tracker calls
//! it per camera and frame, the evaluators call it for CLEAR MOT, IDF1 and
//! OSPA(2). The algorithm is the shortest-augmenting-path variant of
//! Jonker-Volgenant described by Crouse (2016, "On implementing 2D rectangular
//! assignment algorithms"), `O(n^2 m)` for `n <= m`.
//!
//! Infeasible pairs (non-finite costs) are replaced by one large finite cost so
//! that the dual updates stay finite; the large cost exceeds any difference of
//! feasible totals, so the solver first maximises the number of feasible pairs
//! and then minimises their cost. Infeasible pairs are dropped from the result.

/// Row-major `rows x cols` cost matrix; non-finite entries (inf/NaN) are infeasible pairs.
/// Returns for each row the assigned column or None. The result is a maximum-cardinality
/// matching over feasible pairs that has minimum total cost among those.
///
/// Allocates a fresh [`Solver`]; hot loops should keep one and call
/// [`Solver::solve`] instead.
///
/// # Panics
/// If `cost.len() != rows * cols` (a caller bug, not bad input).
pub fn solve(cost: &[f64], rows: usize, cols: usize) -> Vec<Option<usize>> {
    Solver::default().solve(cost, rows, cols).to_vec()
}

/// Reusable workspace for [`solve`]: repeated calls on matrices of similar
/// size do not allocate.
#[derive(Debug, Default, Clone)]
pub struct Solver {
    /// Working matrix, `n x m` with `n <= m` (transposed when needed).
    work: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    shortest: Vec<f64>,
    path: Vec<usize>,
    col4row: Vec<usize>,
    row4col: Vec<usize>,
    visited_rows: Vec<bool>,
    visited_cols: Vec<bool>,
    remaining: Vec<usize>,
    /// The answer, one entry per row of the caller's matrix.
    result: Vec<Option<usize>>,
}

/// Marks an unassigned row or column in the internal index arrays.
const NONE: usize = usize::MAX;

impl Solver {
    /// A solver with empty workspace.
    pub fn new() -> Self {
        Self::default()
    }

    /// Same contract as [`solve`]; the returned slice lives until the next call.
    ///
    /// # Panics
    /// If `cost.len() != rows * cols` (a caller bug, not bad input).
    pub fn solve(&mut self, cost: &[f64], rows: usize, cols: usize) -> &[Option<usize>] {
        assert_eq!(cost.len(), rows * cols, "cost matrix is not rows x cols");
        self.result.clear();
        self.result.resize(rows, None);
        if rows == 0 || cols == 0 {
            return &self.result;
        }
        if rows <= cols && self.distinct_row_minima(cost, rows, cols) {
            return &self.result;
        }
        if rows * cols >= SPLIT_FROM {
            if let Some(parts) = components(cost, rows, cols) {
                // Independent blocks: each is solved on its own rows and
                // feasible columns, so the work follows the feasible pairs,
                // not rows x cols.
                let mut inner = Solver::default();
                let mut sub = Vec::new();
                for (part_rows, part_cols) in parts {
                    sub.clear();
                    for &r in &part_rows {
                        sub.extend(part_cols.iter().map(|&c| cost[r * cols + c]));
                    }
                    let answer = inner.solve(&sub, part_rows.len(), part_cols.len());
                    for (k, a) in answer.iter().enumerate() {
                        self.result[part_rows[k]] = a.map(|j| part_cols[j]);
                    }
                }
                return &self.result;
            }
        }
        self.solve_dense(cost, rows, cols)
    }

    /// The shortest-augmenting-path search on the whole matrix.
    fn solve_dense(&mut self, cost: &[f64], rows: usize, cols: usize) -> &[Option<usize>] {
        reset(&mut self.result, rows, None);
        let transposed = rows > cols;
        let (n, m) = if transposed {
            (cols, rows)
        } else {
            (rows, cols)
        };
        self.result.iter_mut().for_each(|r| *r = None);
        if !self.load(cost, rows, cols, transposed) {
            // Nothing feasible: every row stays unassigned.
            return &self.result;
        }
        self.run(n, m);
        for (r, &c) in self.col4row[..n].iter().enumerate() {
            let (row, col) = if transposed { (c, r) } else { (r, c) };
            if cost[row * cols + col].is_finite() {
                self.result[row] = Some(col);
            }
        }
        &self.result
    }

    /// The common easy case, solved without the search: when each row has
    /// one feasible column strictly cheaper than its others and no two rows
    /// share it, those columns are the unique optimum (the sum of the row
    /// minima bounds every complete matching from below, and every row is
    /// paired, so none has more pairs). The tracker's matrices mostly are
    /// like this: one clear detection per person and camera. Leaves the
    /// answer in `result` and returns true, or returns false having changed
    /// nothing the search needs.
    fn distinct_row_minima(&mut self, cost: &[f64], rows: usize, cols: usize) -> bool {
        reset(&mut self.visited_cols, cols, false);
        for r in 0..rows {
            let row = &cost[r * cols..(r + 1) * cols];
            let (mut best, mut lowest, mut second) = (NONE, f64::INFINITY, f64::INFINITY);
            for (c, &x) in row.iter().enumerate() {
                if !x.is_finite() {
                    continue;
                }
                if x < lowest {
                    (best, second, lowest) = (c, lowest, x);
                } else if x < second {
                    second = x;
                }
            }
            if best == NONE || lowest == second || self.visited_cols[best] {
                return false;
            }
            self.visited_cols[best] = true;
            self.result[r] = Some(best);
        }
        true
    }

    /// Copies `cost` into the `n x m` working matrix (transposing if asked)
    /// with infeasible entries replaced by a large finite cost. Returns false
    /// when no entry is feasible.
    fn load(&mut self, cost: &[f64], rows: usize, cols: usize, transposed: bool) -> bool {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &c in cost.iter().filter(|c| c.is_finite()) {
            lo = lo.min(c);
            hi = hi.max(c);
        }
        if lo > hi {
            return false;
        }
        // Every complete matching has min(rows, cols) pairs; one infeasible pair
        // more must cost more than any spread of the feasible ones. Shifting by
        // `lo` keeps all working costs non-negative, which also keeps the
        // magnitudes (and the rounding) small.
        let pairs = rows.min(cols) as f64;
        let big = (hi - lo + 1.0) * (pairs + 1.0);
        let shifted = |c: f64| if c.is_finite() { c - lo } else { big };
        self.work.clear();
        if transposed {
            for c in 0..cols {
                self.work
                    .extend((0..rows).map(|r| shifted(cost[r * cols + c])));
            }
        } else {
            self.work.extend(cost.iter().map(|&c| shifted(c)));
        }
        true
    }

    /// Shortest augmenting path on the `n x m` working matrix, `n <= m`, all
    /// entries finite. Leaves the assignment in `col4row`.
    fn run(&mut self, n: usize, m: usize) {
        reset(&mut self.u, n, 0.0);
        reset(&mut self.v, m, 0.0);
        reset(&mut self.col4row, n, NONE);
        reset(&mut self.row4col, m, NONE);
        reset(&mut self.path, m, NONE);
        for cur_row in 0..n {
            let (sink, min_val) = self.augmenting_path(n, m, cur_row);
            self.update_duals(n, m, cur_row, min_val);
            self.augment(cur_row, sink);
        }
    }

    /// Dijkstra over reduced costs from `cur_row` until an unassigned column
    /// is reached; returns that column and the path length.
    fn augmenting_path(&mut self, n: usize, m: usize, cur_row: usize) -> (usize, f64) {
        reset(&mut self.shortest, m, f64::INFINITY);
        reset(&mut self.visited_rows, n, false);
        reset(&mut self.visited_cols, m, false);
        self.remaining.clear();
        // Reversed so that ties go to the lowest column index, as in scipy.
        self.remaining.extend((0..m).rev());
        let mut min_val = 0.0;
        let mut i = cur_row;
        loop {
            self.visited_rows[i] = true;
            let row = &self.work[i * m..(i + 1) * m];
            let mut best = NONE;
            let mut lowest = f64::INFINITY;
            for (k, &j) in self.remaining.iter().enumerate() {
                let reduced = min_val + row[j] - self.u[i] - self.v[j];
                if reduced < self.shortest[j] {
                    self.path[j] = i;
                    self.shortest[j] = reduced;
                }
                // Among equally short, prefer a free column: it ends the search.
                let s = self.shortest[j];
                if s < lowest || (s == lowest && self.row4col[j] == NONE) {
                    lowest = s;
                    best = k;
                }
            }
            // All costs are finite, so some column is always reachable.
            min_val = lowest;
            let j = self.remaining.swap_remove(best);
            self.visited_cols[j] = true;
            if self.row4col[j] == NONE {
                return (j, min_val);
            }
            i = self.row4col[j];
        }
    }

    /// Keeps reduced costs non-negative and tight along the new path.
    fn update_duals(&mut self, n: usize, m: usize, cur_row: usize, min_val: f64) {
        self.u[cur_row] += min_val;
        for i in 0..n {
            if self.visited_rows[i] && i != cur_row {
                self.u[i] += min_val - self.shortest[self.col4row[i]];
            }
        }
        for j in 0..m {
            if self.visited_cols[j] {
                self.v[j] -= min_val - self.shortest[j];
            }
        }
    }

    /// Flips the assignment along the path from `sink` back to `cur_row`.
    fn augment(&mut self, cur_row: usize, sink: usize) {
        let mut j = sink;
        loop {
            let i = self.path[j];
            self.row4col[j] = i;
            std::mem::swap(&mut self.col4row[i], &mut j);
            if i == cur_row {
                break;
            }
        }
    }
}

/// Matrices at least this large are split into independent blocks first.
const SPLIT_FROM: usize = 1 << 14;

/// The blocks of `cost` that share no feasible column, as (rows, feasible
/// columns) in increasing order; `None` when it is one block (or nothing
/// would be saved). A pair in different blocks is infeasible, so the
/// optimum is the union of the blocks' optima.
fn components(cost: &[f64], rows: usize, cols: usize) -> Option<Vec<(Vec<usize>, Vec<usize>)>> {
    // Union-find over rows (0..rows) and columns (rows..rows + cols).
    let mut parent: Vec<usize> = (0..rows + cols).collect();
    fn find(parent: &mut [usize], mut x: usize) -> usize {
        while parent[x] != x {
            parent[x] = parent[parent[x]];
            x = parent[x];
        }
        x
    }
    let mut feasible = 0usize;
    for r in 0..rows {
        for (c, x) in cost[r * cols..(r + 1) * cols].iter().enumerate() {
            if x.is_finite() {
                feasible += 1;
                let (a, b) = (find(&mut parent, r), find(&mut parent, rows + c));
                if a != b {
                    parent[a.max(b)] = a.min(b);
                }
            }
        }
    }
    let mut block_of = vec![usize::MAX; rows + cols];
    let mut parts: Vec<(Vec<usize>, Vec<usize>)> = Vec::new();
    for r in 0..rows {
        let root = find(&mut parent, r);
        if block_of[root] == usize::MAX {
            block_of[root] = parts.len();
            parts.push((Vec::new(), Vec::new()));
        }
        parts[block_of[root]].0.push(r);
    }
    for c in 0..cols {
        let root = find(&mut parent, rows + c);
        // A column no row can take belongs to no block.
        if block_of[root] != usize::MAX {
            parts[block_of[root]].1.push(c);
        }
    }
    let largest = parts
        .iter()
        .map(|(r, c)| r.len() * c.len())
        .max()
        .unwrap_or(0);
    // Worth it only when the blocks are much smaller than the matrix.
    (largest * 2 <= rows * cols && feasible > 0).then_some(parts)
}

/// Clears `buf` and fills it with `len` copies of `value`, keeping capacity.
fn reset<T: Copy>(buf: &mut Vec<T>, len: usize, value: T) {
    buf.clear();
    buf.resize(len, value);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tiny deterministic generator so the tests need no extra crate.
    struct Lcg(u64);

    impl Lcg {
        fn next_u32(&mut self) -> u32 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 33) as u32
        }
        fn uniform(&mut self) -> f64 {
            f64::from(self.next_u32()) / f64::from(u32::MAX)
        }
        fn below(&mut self, n: u32) -> usize {
            (self.next_u32() % n) as usize
        }
    }

    /// Best (cardinality, cost) over all partial matchings, by enumeration.
    fn brute_force(cost: &[f64], rows: usize, cols: usize) -> (usize, f64) {
        fn go(
            cost: &[f64],
            rows: usize,
            cols: usize,
            row: usize,
            used: &mut [bool],
            acc: (usize, f64),
            best: &mut (usize, f64),
        ) {
            if row == rows {
                if acc.0 > best.0 || (acc.0 == best.0 && acc.1 < best.1) {
                    *best = acc;
                }
                return;
            }
            go(cost, rows, cols, row + 1, used, acc, best);
            for c in 0..cols {
                let x = cost[row * cols + c];
                if !used[c] && x.is_finite() {
                    used[c] = true;
                    go(
                        cost,
                        rows,
                        cols,
                        row + 1,
                        used,
                        (acc.0 + 1, acc.1 + x),
                        best,
                    );
                    used[c] = false;
                }
            }
        }
        let mut best = (0, 0.0);
        go(
            cost,
            rows,
            cols,
            0,
            &mut vec![false; cols],
            (0, 0.0),
            &mut best,
        );
        best
    }

    /// Checks that `result` is a valid matching and returns (cardinality, cost).
    fn score(cost: &[f64], cols: usize, result: &[Option<usize>]) -> (usize, f64) {
        let mut used = vec![false; cols];
        let mut total = (0, 0.0);
        for (r, c) in result.iter().enumerate() {
            if let Some(c) = *c {
                assert!(!used[c], "column {c} assigned twice");
                used[c] = true;
                let x = cost[r * cols + c];
                assert!(x.is_finite(), "infeasible pair ({r}, {c}) returned");
                total.0 += 1;
                total.1 += x;
            }
        }
        total
    }

    #[test]
    fn matches_brute_force_on_random_small_matrices() {
        let mut rng = Lcg(12345);
        let mut solver = Solver::new();
        for trial in 0..4000 {
            let rows = rng.below(7);
            let cols = rng.below(7);
            let p_infeasible = [0.0, 0.2, 0.5, 0.9][trial % 4];
            let integer = trial % 3 == 0; // integer costs provoke ties
            let cost: Vec<f64> = (0..rows * cols)
                .map(|_| {
                    if rng.uniform() < p_infeasible {
                        [f64::INFINITY, f64::NAN, f64::NEG_INFINITY][rng.below(3)]
                    } else if integer {
                        rng.below(5) as f64 - 2.0
                    } else {
                        rng.uniform() * 20.0 - 10.0
                    }
                })
                .collect();
            let expected = brute_force(&cost, rows, cols);
            let got = score(&cost, cols, solver.solve(&cost, rows, cols));
            assert_eq!(got.0, expected.0, "cardinality, trial {trial}: {cost:?}");
            assert!(
                (got.1 - expected.1).abs() < 1e-9,
                "cost {} vs {}, trial {trial}: {cost:?}",
                got.1,
                expected.1
            );
            assert_eq!(solve(&cost, rows, cols).len(), rows);
        }
    }

    /// The tracker's shape: `n` tracks, `m` detections with negative pair
    /// costs (many gated out), then one zero-cost miss column per track.
    /// Sparse gates make most of these take the row-minima shortcut, dense
    /// ones and ties the search.
    #[test]
    fn tracker_shaped_matrices_match_brute_force() {
        let mut rng = Lcg(777);
        let mut solver = Solver::new();
        for trial in 0..3000 {
            let (n, m) = (1 + rng.below(5), rng.below(5));
            let cols = m + n;
            let p_gated = [0.9, 0.7, 0.3][trial % 3];
            let mut cost = vec![f64::INFINITY; n * cols];
            for i in 0..n {
                cost[i * cols + m + i] = 0.0;
                for j in 0..m {
                    if rng.uniform() >= p_gated {
                        cost[i * cols + j] = if trial % 5 == 0 {
                            -(rng.below(3) as f64)
                        } else {
                            -rng.uniform() * 10.0
                        };
                    }
                }
            }
            let expected = brute_force(&cost, n, cols);
            let got = score(&cost, cols, solver.solve(&cost, n, cols));
            assert_eq!(got.0, expected.0, "trial {trial}: {cost:?}");
            assert!((got.1 - expected.1).abs() < 1e-9, "trial {trial}: {cost:?}");
        }
    }

    #[test]
    fn empty_and_all_infeasible() {
        assert!(solve(&[], 0, 0).is_empty());
        assert!(solve(&[], 0, 4).is_empty());
        assert_eq!(solve(&[], 3, 0), vec![None; 3]);
        let inf = f64::INFINITY;
        assert_eq!(solve(&[inf, f64::NAN, inf, inf], 2, 2), vec![None, None]);
    }

    #[test]
    fn prefers_more_pairs_over_lower_cost() {
        // One pair of cost 0 versus two pairs of cost 100 each.
        let inf = f64::INFINITY;
        let cost = [0.0, 100.0, 100.0, inf];
        assert_eq!(solve(&cost, 2, 2), vec![Some(1), Some(0)]);
    }

    #[test]
    fn rectangular_both_ways() {
        let wide = [3.0, 1.0, 2.0, 1.0, 5.0, 0.5];
        assert_eq!(solve(&wide, 2, 3), vec![Some(1), Some(2)]);
        let tall = [3.0, 1.0, 1.0, 5.0, 2.0, 0.5];
        assert_eq!(solve(&tall, 3, 2), vec![None, Some(0), Some(1)]);
    }

    #[test]
    fn workspace_is_reusable_across_sizes() {
        let mut solver = Solver::new();
        assert_eq!(
            solver.solve(&[1.0, 0.0, 0.0, 1.0], 2, 2),
            &[Some(1), Some(0)]
        );
        assert_eq!(solver.solve(&[2.0, 1.0, 3.0], 1, 3), &[Some(1)]);
        assert_eq!(solver.solve(&[2.0, 1.0, 3.0], 3, 1), &[None, Some(0), None]);
    }

    #[test]
    fn independent_blocks_solve_as_the_whole_matrix() {
        // Tracker-like matrices above SPLIT_FROM: rows in spatial clusters
        // that see only their own columns, plus one miss column per row.
        let mut rng = Lcg(11);
        for _ in 0..20 {
            let rows = 40 + rng.below(60);
            let dets = 300 + rng.below(200);
            let cols = dets + rows;
            let clusters = 1 + rng.below(12);
            let mut cost = vec![f64::INFINITY; rows * cols];
            for r in 0..rows {
                cost[r * cols + dets + r] = 0.0;
                for c in 0..dets {
                    if c % clusters == r % clusters && rng.uniform() < 0.3 {
                        cost[r * cols + c] = -5.0 * rng.uniform();
                    }
                }
            }
            assert!(rows * cols >= SPLIT_FROM);
            let split = solve(&cost, rows, cols);
            let dense = Solver::default().solve_dense(&cost, rows, cols).to_vec();
            let total = |a: &[Option<usize>]| -> f64 {
                a.iter()
                    .enumerate()
                    .filter_map(|(r, c)| c.map(|c| cost[r * cols + c]))
                    .sum()
            };
            assert!((total(&split) - total(&dense)).abs() < 1e-9);
            assert_eq!(split, dense);
        }
    }
}
