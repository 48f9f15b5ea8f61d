//! The buffers of a small dense LU factorisation with partial pivoting (row-major, in place,
//! no allocation after construction; the arithmetic is `invdyn::dense`'s): the square
//! systems here are 48×48 (eq. 14) and 92×92 (index-1 forward dynamics) for the benchmark.

/// LU factors of a square matrix, P A = L U, stored in place.
#[derive(Clone, Debug)]
pub(crate) struct Lu {
    n: usize,
    a: Vec<f64>,
    piv: Vec<usize>,
}

impl Lu {
    pub(crate) fn new(n: usize) -> Lu {
        Lu {
            n,
            a: vec![0.0; n * n],
            piv: vec![0; n],
        }
    }

    /// The matrix buffer (row-major n × n) to fill before [`factor`](Self::factor).
    pub(crate) fn matrix_mut(&mut self) -> &mut [f64] {
        &mut self.a
    }

    /// Factors the matrix in place (`invdyn::dense::lu_factor`). Returns false when a pivot
    /// is not finite or at most `rel_tol` times the largest entry of the matrix.
    pub(crate) fn factor(&mut self, rel_tol: f64) -> bool {
        invdyn::dense::lu_factor(&mut self.a, self.n, &mut self.piv, rel_tol)
    }

    /// Solves A x = b in place (b ← x) with the last successful factorisation.
    pub(crate) fn solve(&self, b: &mut [f64]) {
        invdyn::dense::lu_solve(&self.a, self.n, &self.piv, b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_permuted_system() {
        let mut lu = Lu::new(3);
        lu.matrix_mut()
            .copy_from_slice(&[0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 3.0, 0.0, 1.0]);
        assert!(lu.factor(1e-14));
        // A [1, 2, 3] = [7, 3, 6]
        let mut b = [7.0, 3.0, 6.0];
        lu.solve(&mut b);
        for (x, e) in b.iter().zip([1.0, 2.0, 3.0]) {
            assert!((x - e).abs() < 1e-14);
        }
        let mut s = Lu::new(2);
        s.matrix_mut().copy_from_slice(&[1.0, 2.0, 2.0, 4.0]);
        assert!(!s.factor(1e-12));
    }
}
