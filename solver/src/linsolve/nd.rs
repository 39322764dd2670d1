//! Nested-dissection column ordering for sparse LU with partial pivoting, in pure Rust.
//!
//! George's nested dissection (George 1973, SIAM J. Numer. Anal. 10:345) with separators
//! from breadth-first level structures rooted at a pseudo-peripheral node (George & Liu
//! 1979, ACM TOMS 5:284; "automatic nested dissection", George & Liu 1981, ch. 8). Parts
//! below [`LEAF`] vertices are ordered by AMD (Amestoy, Davis, Duff 1996, faer's `amd`).
//!
//! Why separators two levels wide: with partial pivoting the factors are bounded by the
//! Cholesky factor of AᵀA (George & Ng 1987), so the parts must be independent in G(AᵀA),
//! where columns are adjacent when they share a row. In the graph G of A + Aᵀ, two
//! consecutive BFS levels L_m ∪ L_{m+1} separate G(AᵀA): a row adjacent to a vertex of level
//! < m has level ≤ m, one adjacent to a vertex of level > m+1 has level ≥ m+1, so no row
//! touches both sides. (Working on G(A+Aᵀ) instead of forming AᵀA keeps the graph ~5×
//! smaller for Q2 matrices.) This is what METIS-on-AᵀA orderings achieve in SuperLU and
//! UMFPACK; on 2D FEM meshes nested dissection gives asymptotically less fill and fewer
//! flops than minimum degree.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::amd;
use faer::sparse::SymbolicSparseColMatRef;

use crate::sparse::SparsityPattern;

/// Parts at most this large are not dissected further but ordered by AMD.
pub const LEAF: usize = 200;

/// Undirected graph of A + Aᵀ without self loops, adjacency lists sorted.
struct Graph {
    xadj: Vec<usize>,
    adj: Vec<usize>,
}

impl Graph {
    fn from_pattern(p: &SparsityPattern) -> Self {
        let (n, cp, ri) = (p.n(), p.col_ptr(), p.row_idx());
        let mut deg = vec![0usize; n + 1];
        for j in 0..n {
            for &i in &ri[cp[j]..cp[j + 1]] {
                if i != j {
                    deg[i + 1] += 1;
                    deg[j + 1] += 1;
                }
            }
        }
        for i in 0..n {
            deg[i + 1] += deg[i];
        }
        let mut next = deg.clone();
        let mut adj = vec![0usize; deg[n]];
        for j in 0..n {
            for &i in &ri[cp[j]..cp[j + 1]] {
                if i != j {
                    adj[next[i]] = j;
                    next[i] += 1;
                    adj[next[j]] = i;
                    next[j] += 1;
                }
            }
        }
        // Sort and deduplicate (an entry and its transpose give the same edge twice).
        let mut xadj = Vec::with_capacity(n + 1);
        xadj.push(0);
        let mut out = Vec::with_capacity(adj.len());
        for v in 0..n {
            let s = &mut adj[deg[v]..deg[v + 1]];
            s.sort_unstable();
            let start = out.len();
            for &w in s.iter() {
                if out.len() == start || *out.last().unwrap() != w {
                    out.push(w);
                }
            }
            xadj.push(out.len());
        }
        Self { xadj, adj: out }
    }

    fn nbrs(&self, v: usize) -> &[usize] {
        &self.adj[self.xadj[v]..self.xadj[v + 1]]
    }
}

struct Dissector<'g> {
    g: &'g Graph,
    /// Set id of every vertex: a vertex takes part in the current call iff `set[v] == id`.
    set: Vec<u32>,
    next_id: u32,
    level: Vec<u32>,
    order: Vec<usize>,
    queue: Vec<usize>,
    top_separator: Option<usize>,
}

impl Dissector<'_> {
    fn fresh(&mut self, nodes: &[usize]) -> u32 {
        self.next_id += 1;
        let id = self.next_id;
        for &v in nodes {
            self.set[v] = id;
        }
        id
    }

    /// BFS inside set `id` from `root`; fills `self.queue` in BFS order and returns the
    /// level widths.
    fn bfs(&mut self, id: u32, root: usize) -> Vec<usize> {
        self.queue.clear();
        self.queue.push(root);
        self.level[root] = 0;
        // `set[v] == id` means unvisited in this BFS; visited vertices get id + 1 and are
        // restored below.
        self.set[root] = id + 1;
        let mut widths = vec![1usize];
        let mut head = 0;
        while head < self.queue.len() {
            let v = self.queue[head];
            head += 1;
            let lv = self.level[v] + 1;
            for &w in self.g.nbrs(v) {
                if self.set[w] == id {
                    self.set[w] = id + 1;
                    self.level[w] = lv;
                    self.queue.push(w);
                    if widths.len() <= lv as usize {
                        widths.push(0);
                    }
                    widths[lv as usize] += 1;
                }
            }
        }
        for &v in &self.queue {
            self.set[v] = id;
        }
        widths
    }

    fn dissect(&mut self, nodes: Vec<usize>, depth: usize) {
        if nodes.len() <= LEAF {
            self.leaf(&nodes);
            return;
        }
        // Ids come in pairs (id, id + 1) because of the BFS marking.
        let id = self.fresh(&nodes);
        self.next_id += 1;
        // Pseudo-peripheral root (George & Liu 1979): restart from a minimum-degree vertex
        // of the last level while the eccentricity grows.
        let mut root = nodes[0];
        let mut widths = self.bfs(id, root);
        if self.queue.len() < nodes.len() {
            // Disconnected: the component of `root`, then the rest; no separator needed.
            let comp = self.queue.clone();
            for &v in &comp {
                self.set[v] = id + 1;
            }
            let rest: Vec<usize> = nodes.into_iter().filter(|&v| self.set[v] == id).collect();
            self.dissect(comp, depth);
            self.dissect(rest, depth);
            return;
        }
        for _ in 0..4 {
            let h = widths.len() - 1;
            let last = self
                .queue
                .iter()
                .copied()
                .filter(|&v| self.level[v] as usize == h)
                .min_by_key(|&v| self.g.nbrs(v).len())
                .unwrap();
            let w2 = self.bfs(id, last);
            if w2.len() > widths.len() {
                root = last;
                widths = w2;
            } else {
                // Re-run from the kept root so `level` matches `widths`.
                widths = self.bfs(id, root);
                break;
            }
        }
        let h = widths.len();
        if h < 5 {
            self.leaf(&nodes);
            return;
        }
        // Separator L_m ∪ L_{m+1}: the narrowest pair with at least 40% of the vertices on
        // each side, else the pair at the median.
        let total = nodes.len();
        let mut before = vec![0usize; h + 1];
        for l in 0..h {
            before[l + 1] = before[l] + widths[l];
        }
        let mut best: Option<(usize, usize)> = None;
        for m in 1..h - 2 {
            let (lo, hi) = (before[m], total - before[m + 2]);
            if 5 * lo >= 2 * total && 5 * hi >= 2 * total {
                let w = widths[m] + widths[m + 1];
                if best.is_none_or(|(_, bw)| w < bw) {
                    best = Some((m, w));
                }
            }
        }
        let m = best.map_or_else(
            || {
                (1..h - 2)
                    .find(|&m| 2 * before[m + 1] >= total)
                    .unwrap_or(h / 2)
            },
            |(m, _)| m,
        );
        let (mut p1, mut p2, mut sep) = (Vec::new(), Vec::new(), Vec::new());
        for &v in &self.queue {
            let l = self.level[v] as usize;
            if l < m {
                p1.push(v);
            } else if l > m + 1 {
                p2.push(v);
            } else {
                sep.push(v);
            }
        }
        if depth == 0 && self.top_separator.is_none() {
            self.top_separator = Some(sep.len());
        }
        self.dissect(p1, depth + 1);
        self.dissect(p2, depth + 1);
        // The separator is eliminated last, itself ordered by AMD.
        self.leaf(&sep);
    }

    /// AMD on the subgraph induced by `nodes`, appended to the order.
    fn leaf(&mut self, nodes: &[usize]) {
        let k = nodes.len();
        if k <= 2 {
            self.order.extend_from_slice(nodes);
            return;
        }
        let id = self.fresh(nodes);
        // Local numbering through `level` (free at this point).
        for (li, &v) in nodes.iter().enumerate() {
            self.level[v] = li as u32;
        }
        let mut col_ptr = Vec::with_capacity(k + 1);
        col_ptr.push(0usize);
        let mut row_idx = Vec::new();
        for &v in nodes {
            let start = row_idx.len();
            for &w in self.g.nbrs(v) {
                if self.set[w] == id {
                    row_idx.push(self.level[w] as usize);
                }
            }
            row_idx[start..].sort_unstable();
            col_ptr.push(row_idx.len());
        }
        let (mut perm, mut inv) = (vec![0usize; k], vec![0usize; k]);
        let a = SymbolicSparseColMatRef::new_checked(k, k, &col_ptr, None, &row_idx);
        let ok = MemBuffer::try_new(amd::order_scratch::<usize>(k, row_idx.len()))
            .ok()
            .and_then(|mut mem| {
                amd::order(
                    &mut perm,
                    &mut inv,
                    a,
                    amd::Control::default(),
                    MemStack::new(&mut mem),
                )
                .ok()
            })
            .is_some();
        if ok {
            self.order.extend(perm.iter().map(|&l| nodes[l]));
        } else {
            self.order.extend_from_slice(nodes);
        }
    }
}

/// Nested-dissection column ordering of a square pattern: `perm[k]` is the column
/// eliminated k-th.
pub fn nested_dissection(p: &SparsityPattern) -> Vec<usize> {
    nested_dissection_impl(p).0
}

/// The ordering and the size of the first (top-level) separator, which the order ends with.
fn nested_dissection_impl(p: &SparsityPattern) -> (Vec<usize>, Option<usize>) {
    let n = p.n();
    let g = Graph::from_pattern(p);
    let mut d = Dissector {
        g: &g,
        set: vec![0; n],
        next_id: 0,
        level: vec![0; n],
        order: Vec::with_capacity(n),
        queue: Vec::new(),
        top_separator: None,
    };
    d.dissect((0..n).collect(), 0);
    debug_assert_eq!(d.order.len(), n);
    (d.order, d.top_separator)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linsolve::testmat::{q2p1_saddle_point, SaddleOptions};

    #[test]
    fn is_a_permutation_including_disconnected_parts() {
        // Two disconnected saddle-point blocks side by side, plus isolated vertices.
        let a = q2p1_saddle_point(8, SaddleOptions::stokes());
        let (n1, cp, ri) = (a.n(), a.pattern.col_ptr(), a.pattern.row_idx());
        let n = 2 * n1 + 3;
        let mut cols = vec![Vec::new(); n];
        for j in 0..n1 {
            for &i in &ri[cp[j]..cp[j + 1]] {
                cols[j].push(i);
                cols[j + n1].push(i + n1);
            }
        }
        for (j, c) in cols.iter_mut().enumerate().skip(2 * n1) {
            c.push(j);
        }
        let p = SparsityPattern::from_columns(n, cols);
        let perm = nested_dissection(&p);
        let mut seen = vec![false; n];
        for &j in &perm {
            assert!(!seen[j]);
            seen[j] = true;
        }
        assert!(seen.iter().all(|&s| s));
    }

    #[test]
    fn top_separator_splits_the_graph_of_ata() {
        // The order ends with the top-level separator: removing it must split G(AᵀA) into
        // at least two components, the two largest each a sizeable share of the rest, and
        // the separator must be a minor part (it is O(√n) on a 2D mesh: here one diagonal band
        // two BFS levels, i.e. about one cell, wide).
        let a = q2p1_saddle_point(16, SaddleOptions::stokes());
        let (perm, top) = nested_dissection_impl(&a.pattern);
        let n = a.n();
        let (cp, ri) = (a.pattern.col_ptr(), a.pattern.row_idx());
        let sep_len = top.expect("a 2D mesh of this size is dissected");
        assert!(sep_len * 4 < n, "separator {sep_len} of {n}");
        let mut removed = vec![false; n];
        for &j in &perm[n - sep_len..] {
            removed[j] = true;
        }
        // Components in G(AᵀA) of what remains: columns j, k adjacent if they share a row.
        let mut comp = vec![usize::MAX; n];
        let mut sizes = Vec::new();
        for s in 0..n {
            if removed[s] || comp[s] != usize::MAX {
                continue;
            }
            let c = sizes.len();
            let mut stack = vec![s];
            comp[s] = c;
            let mut size = 0;
            while let Some(j) = stack.pop() {
                size += 1;
                for &r in &ri[cp[j]..cp[j + 1]] {
                    // Row r's columns = column r's rows (symmetric pattern).
                    for &k in &ri[cp[r]..cp[r + 1]] {
                        if !removed[k] && comp[k] == usize::MAX {
                            comp[k] = c;
                            stack.push(k);
                        }
                    }
                }
            }
            sizes.push(size);
        }
        sizes.sort_unstable();
        assert!(sizes.len() >= 2, "no split: {sizes:?}");
        let rest = n - sep_len;
        assert!(sizes[sizes.len() - 2] * 5 >= rest, "unbalanced: {sizes:?}");
    }
}
