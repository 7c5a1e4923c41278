//! The thin QR decomposition of a tall matrix (a track's Jacobian: tens of
//! thousands of rows, tens of columns) by blocks of rows, the blocks on all cores
//! (TSQR: Demmel, Grigori, Hoemmen and Langou, "Communication-optimal parallel and
//! sequential QR and LU factorizations", SIAM J. Sci. Comput. 34, 2012).
//!
//! J = [J_1; J_2; ...], each J_b = Q_b R_b (Householder, nalgebra), then the
//! stacked triangles [R_1; R_2; ...] = Q_t R: J = diag(Q_b) Q_t R, so that R is
//! J's triangle and Q = diag(Q_b) Q_t its orthonormal columns. As stable as one
//! Householder QR of J (each step is one), and each block's reflections sweep a
//! block that stays in the cache, where one QR of J sweeps the whole of J once per
//! column. Hand-written: nalgebra's QR is the unblocked one, and no well-kept
//! crate of the dependency tree has a tall-skinny or parallel QR. R (and Q) may
//! differ from nalgebra's QR of J by the signs of its rows (of Q's columns), which
//! no caller depends on: R's singular values, RᵀR = JᵀJ and Q R = J are the same.

use nalgebra::DMatrix;
use rayon::prelude::*;

/// Rows per block: at least this many, and at least twice the columns.
pub const BLOCK_ROWS: usize = 1024;

/// The row blocks of a matrix of `rows` × `cols`: (first row, rows), each at
/// least `2 cols` and [`BLOCK_ROWS`] rows (the last takes what is left over).
fn blocks(rows: usize, cols: usize) -> Vec<(usize, usize)> {
    let size = BLOCK_ROWS.max(2 * cols);
    let count = (rows / size).max(1);
    (0..count)
        .map(|b| {
            let start = b * size;
            let len = if b + 1 == count { rows - start } else { size };
            (start, len)
        })
        .collect()
}

/// J's thin QR as (Q, R): Q rows × min(rows, cols) with orthonormal columns, R
/// min(rows, cols) × cols upper triangular, Q R = J.
pub fn qr(j: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let (rows, cols) = j.shape();
    let parts = blocks(rows, cols);
    if parts.len() == 1 {
        let qr = j.clone().qr();
        return (qr.q(), qr.r());
    }
    let (factors, stacked) = factor_blocks(j, &parts, true);
    let top = stacked.qr();
    let q_top = top.q();
    // Q's rows of block b: Q_b times block b's rows of Q_t.
    let pieces: Vec<DMatrix<f64>> = factors
        .par_iter()
        .zip(stacked_rows(&parts, cols).par_iter())
        .map(|(q_b, &(at, n))| q_b.as_ref().expect("Q asked for") * q_top.rows(at, n))
        .collect();
    let mut q = DMatrix::zeros(rows, q_top.ncols());
    for ((start, len), piece) in parts.iter().zip(pieces) {
        q.rows_mut(*start, *len).copy_from(&piece);
    }
    (q, top.r())
}

/// J's triangle R alone (min(rows, cols) × cols), as [`qr`]'s.
pub fn r(j: &DMatrix<f64>) -> DMatrix<f64> {
    let (rows, cols) = j.shape();
    let parts = blocks(rows, cols);
    if parts.len() == 1 {
        return j.clone().qr().r();
    }
    factor_blocks(j, &parts, false).1.qr().r()
}

/// Each block's QR, in parallel: its Q if `with_q`, and the blocks' triangles
/// stacked in order.
fn factor_blocks(
    j: &DMatrix<f64>,
    parts: &[(usize, usize)],
    with_q: bool,
) -> (Vec<Option<DMatrix<f64>>>, DMatrix<f64>) {
    let cols = j.ncols();
    let factored: Vec<(Option<DMatrix<f64>>, DMatrix<f64>)> = parts
        .par_iter()
        .map(|&(start, len)| {
            let qr = j.rows(start, len).clone_owned().qr();
            (with_q.then(|| qr.q()), qr.r())
        })
        .collect();
    let at = stacked_rows(parts, cols);
    let total = at.last().map_or(0, |&(a, n)| a + n);
    let mut stacked = DMatrix::zeros(total, cols);
    let mut qs = Vec::with_capacity(factored.len());
    for ((q, r_b), &(a, n)) in factored.into_iter().zip(&at) {
        stacked.rows_mut(a, n).copy_from(&r_b);
        qs.push(q);
    }
    (qs, stacked)
}

/// Where each block's triangle lies in the stack: (first row, rows).
fn stacked_rows(parts: &[(usize, usize)], cols: usize) -> Vec<(usize, usize)> {
    let mut at = 0;
    parts
        .iter()
        .map(|&(_, len)| {
            let n = len.min(cols);
            let here = (at, n);
            at += n;
            here
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tall matrix with columns of very different scales and a near-dependent
    /// pair, like a track's Jacobian with its prior's rows.
    fn tall(rows: usize, cols: usize) -> DMatrix<f64> {
        DMatrix::from_fn(rows, cols, |i, k| {
            let x = i as f64 / rows as f64;
            let base = (x * (k as f64 + 1.0) * 3.7).sin() + 0.01 * ((i * 7 + k * 13) % 17) as f64;
            let scale = 10f64.powi(k as i32 % 5 - 2);
            if k == cols - 1 {
                // Nearly the first column: a direction the data barely tell apart.
                scale * ((x * 3.7).sin() + 1e-7 * x)
            } else {
                scale * base
            }
        })
    }

    /// Q R = J, Q's columns orthonormal, R upper triangular, and R's singular
    /// values those of nalgebra's QR of J, over block counts from one to many and
    /// a last block of odd size.
    #[test]
    fn tall_qr_is_a_qr_of_the_whole() {
        for (rows, cols) in [
            (5000, 45),
            (1024 * 3 + 17, 30),
            (900, 45),
            (40, 45),
            (2100, 8),
        ] {
            let j = tall(rows, cols);
            let (q, r) = qr(&j);
            let scale = j.amax();
            assert!(
                (&q * &r - &j).amax() <= 1e-12 * scale,
                "{rows} x {cols}: QR"
            );
            let k = q.ncols();
            let qtq = q.tr_mul(&q) - DMatrix::<f64>::identity(k, k);
            assert!(qtq.amax() <= 1e-12, "{rows} x {cols}: orthonormal");
            for i in 0..r.nrows() {
                for c in 0..i.min(r.ncols()) {
                    assert_eq!(r[(i, c)], 0.0, "{rows} x {cols}: triangular");
                }
            }
            let ours = r.clone().svd(false, false).singular_values;
            let theirs = j.clone().qr().r().svd(false, false).singular_values;
            let top = theirs.max();
            for (a, b) in ours.iter().zip(theirs.iter()) {
                assert!((a - b).abs() <= 1e-12 * top, "{rows} x {cols}: {a} vs {b}");
            }
            assert_eq!(super::r(&j), r, "{rows} x {cols}: r() is qr()'s R");
        }
    }
}
