//! The D3Q19 velocity set: 19 discrete velocities (rest, 6 faces, 12 edges of the unit cube).
//!
//! Ordered like Palabos's `D3Q19Descriptor`: direction `i` and `i + 9` are opposite for
//! `i = 1..=9`, so the two-relaxation-time collision pairs `(i, i + 9)` without a look-up table
//! and a deck written for Palabos uses the same numbering.

/// Number of discrete velocities.
pub const Q: usize = 19;

/// Half of the moving directions: `i` and `i + HALF` are opposite for `i = 1..=HALF`.
pub const HALF: usize = 9;

/// Discrete velocities in lattice units (cells per time step).
pub const C: [[i32; 3]; Q] = [
    [0, 0, 0],
    [-1, 0, 0],
    [0, -1, 0],
    [0, 0, -1],
    [-1, -1, 0],
    [-1, 1, 0],
    [-1, 0, -1],
    [-1, 0, 1],
    [0, -1, -1],
    [0, -1, 1],
    [1, 0, 0],
    [0, 1, 0],
    [0, 0, 1],
    [1, 1, 0],
    [1, -1, 0],
    [1, 0, 1],
    [1, 0, -1],
    [0, 1, 1],
    [0, 1, -1],
];

/// Lattice weights: 1/3 rest, 1/18 faces, 1/36 edges (Qian, d'Humières & Lallemand 1992).
pub const W: [f64; Q] = [
    1.0 / 3.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 18.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
    1.0 / 36.0,
];

/// Squared lattice speed of sound, `c_s² = 1/3` (pressure `p = c_s² ρ`).
pub const CS2: f64 = 1.0 / 3.0;

/// The direction opposite to `i`.
pub const fn opposite(i: usize) -> usize {
    if i == 0 {
        0
    } else if i <= HALF {
        i + HALF
    } else {
        i - HALF
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocity_set_is_isotropic_to_second_order() {
        // Σ w = 1, Σ w c = 0, Σ w c_a c_b = c_s² δ_ab: the moments the equilibrium relies on.
        let sum: f64 = W.iter().sum();
        assert!((sum - 1.0).abs() < 1e-15);
        for a in 0..3 {
            let m1: f64 = (0..Q).map(|i| W[i] * C[i][a] as f64).sum();
            assert!(m1.abs() < 1e-15);
            for b in 0..3 {
                let m2: f64 = (0..Q).map(|i| W[i] * (C[i][a] * C[i][b]) as f64).sum();
                let want = if a == b { CS2 } else { 0.0 };
                assert!((m2 - want).abs() < 1e-15, "{a}{b}: {m2}");
            }
        }
        for i in 0..Q {
            let o = opposite(i);
            assert_eq!(opposite(o), i);
            for a in 0..3 {
                assert_eq!(C[o][a], -C[i][a]);
            }
            assert_eq!(W[o], W[i]);
        }
    }
}
