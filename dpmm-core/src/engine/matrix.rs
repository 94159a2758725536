//! The `m x K` matrix of point log-likelihoods of one sweep
//! ([`LikelihoodMatrix`]): one row per item, one column per cluster, columns
//! recycled as clusters are removed and opened.
//!
//! Within a sweep a cluster's parameters never change once it exists, so
//! its column is computed once (at the start, or when the cluster is opened,
//! for the items still to come) and read at every item's step. An entry may
//! be `-inf`, left unevaluated by the screen (`super::rows`), or hold a lower
//! bound (`super::Guards::own_at_bound`).

/// `ll[i * stride + col_of[k]]`: the log-likelihood of item `i` under
/// cluster `k`.
#[derive(Debug, Clone, Default)]
pub(super) struct LikelihoodMatrix {
    pub(super) ll: Vec<f64>,
    pub(super) stride: usize,
    /// Column of each cluster, in cluster order.
    pub(super) col_of: Vec<usize>,
    /// Columns no cluster uses.
    pub(super) free_cols: Vec<usize>,
}

impl LikelihoodMatrix {
    /// A column for the cluster just pushed as index `k` (the matrix doubles
    /// its stride when every column is taken).
    pub(super) fn open_column(&mut self, m: usize, k: usize) {
        debug_assert_eq!(k, self.col_of.len());
        let col = match self.free_cols.pop() {
            Some(c) => c,
            None => {
                let old = self.stride;
                let new = 2 * old;
                let mut ll = vec![0.0; m * new];
                for i in 0..m {
                    ll[i * new..i * new + old].copy_from_slice(&self.ll[i * old..(i + 1) * old]);
                }
                self.ll = ll;
                self.stride = new;
                self.free_cols.extend((old + 1..new).rev());
                old
            }
        };
        self.col_of.push(col);
    }

    /// Give back the column of cluster `k`, removed by swapping the last
    /// cluster into its place (as [`crate::dp::Partition`] does).
    pub(super) fn remove_column(&mut self, k: usize) {
        let col = self.col_of.swap_remove(k);
        self.free_cols.push(col);
    }

    /// Item `i`'s entry for cluster `k`.
    #[must_use]
    #[cfg(test)]
    pub(super) fn entry(&self, i: usize, k: usize) -> f64 {
        self.ll[i * self.stride + self.col_of[k]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_are_recycled_and_the_matrix_grows_keeping_its_entries() {
        let mut mx = LikelihoodMatrix {
            ll: (0..6).map(f64::from).collect(),
            stride: 2,
            col_of: vec![0, 1],
            free_cols: Vec::new(),
        };
        mx.open_column(3, 2);
        assert_eq!(mx.stride, 4);
        assert_eq!(mx.col_of, [0, 1, 2]);
        assert_eq!((mx.entry(2, 0), mx.entry(2, 1)), (4.0, 5.0));
        mx.remove_column(0);
        assert_eq!(mx.col_of, [2, 1]);
        mx.open_column(3, 2);
        assert_eq!(mx.col_of, [2, 1, 0]);
        assert_eq!(mx.entry(1, 2), 2.0);
    }
}
