//! Small normal equations `A x = b`, a handful of unknowns, solved on the stack by Gauss–Jordan
//! elimination with partial pivoting, over a chosen subset of the unknowns. Shared by the σ
//! calibration's non-negative least squares (`gap_calibration.rs`) and the settling's scores
//! (`settling.rs`). Written here: the systems are three to five unknowns, solved at most once a
//! step, and a linear-algebra crate would bring a dependency tree for thirty lines.

/// Solves `a x = b` for the unknowns where `keep` is true, the others held at 0 (their rows and
/// columns left out); `None` when that system is singular.
pub fn solve<const N: usize>(a: &[[f64; N]; N], b: &[f64; N], keep: [bool; N]) -> Option<[f64; N]> {
    // The augmented matrix, with a left-out unknown's row and column those of the identity
    // and its right-hand side 0, so that it comes out 0 and touches nothing else.
    let mut m = [[0.0; N]; N];
    let mut r = [0.0; N];
    for i in 0..N {
        if !keep[i] {
            m[i][i] = 1.0;
            continue;
        }
        r[i] = b[i];
        for j in 0..N {
            if keep[j] {
                m[i][j] = a[i][j];
            }
        }
    }
    for c in 0..N {
        let p = (c..N).max_by(|&x, &y| m[x][c].abs().total_cmp(&m[y][c].abs()))?;
        if m[p][c].abs() < 1e-12 {
            return None;
        }
        m.swap(c, p);
        r.swap(c, p);
        let (pivot, rc) = (m[c], r[c]);
        for (row, ri) in m
            .iter_mut()
            .zip(r.iter_mut())
            .enumerate()
            .filter(|(k, _)| *k != c)
            .map(|(_, x)| x)
        {
            let f = row[c] / pivot[c];
            for (x, pv) in row.iter_mut().zip(&pivot).skip(c) {
                *x -= f * pv;
            }
            *ri -= f * rc;
        }
    }
    let mut x = [0.0; N];
    for i in 0..N {
        x[i] = r[i] / m[i][i];
    }
    x.iter().all(|v| v.is_finite()).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_a_system_and_a_subset_of_it() {
        // x = (1, 2, 3) in a system that needs pivoting (a zero first diagonal).
        let a = [[0.0, 2.0, 1.0], [1.0, 1.0, 0.0], [2.0, 0.0, 4.0]];
        let b = [7.0, 3.0, 14.0];
        let x = solve(&a, &b, [true; 3]).unwrap();
        for (got, want) in x.iter().zip([1.0, 2.0, 3.0]) {
            assert!((got - want).abs() < 1e-12, "{x:?}");
        }
        // The second unknown left out: 1·x₀ + 4·x₂ = 14 and 2·x₀ + … from rows 0 and 2 only.
        let x = solve(&a, &b, [true, false, true]).unwrap();
        assert_eq!(x[1], 0.0);
        // Rows 0 and 2 with columns 0 and 2: [[0, 1], [2, 4]] x = [7, 14] → x₂ = 7, x₀ = −7.
        assert!(
            (x[0] + 7.0).abs() < 1e-12 && (x[2] - 7.0).abs() < 1e-12,
            "{x:?}"
        );
        assert_eq!(
            solve(&[[1.0, 1.0], [1.0, 1.0]], &[1.0, 1.0], [true; 2]),
            None
        );
        assert_eq!(
            solve(&[[1.0, 1.0], [1.0, 1.0]], &[2.0, 1.0], [true, false]),
            Some([2.0, 0.0])
        );
    }
}
