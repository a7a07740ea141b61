//! Binder conversion kinetics of one component: `dβ/dt = −A·exp(−Ea/RT)·f(β)`, `f(β) = β^n`
//! regularised near zero for `n < 1`.

/// One binder component in SI form.
#[derive(Clone, Copy, Debug)]
pub(super) struct Rate {
    pub(super) w: f64,
    pub(super) ln_a: f64,
    pub(super) ea_over_r: f64,
    pub(super) order: f64,
    pub(super) gas: bool,
    pub(super) mobility: f64,
}

/// Regularisation of `β^n` near zero for `n < 1` (keeps the right-hand side Lipschitz).
pub(super) const BETA_DELTA: f64 = 1e-6;

pub(super) fn f_order(beta: f64, n: f64) -> f64 {
    if n == 1.0 {
        beta
    } else {
        beta * (beta * beta + BETA_DELTA * BETA_DELTA).powf(0.5 * (n - 1.0))
    }
}

pub(super) fn df_order(beta: f64, n: f64) -> f64 {
    if n == 1.0 {
        1.0
    } else {
        let s = beta * beta + BETA_DELTA * BETA_DELTA;
        s.powf(0.5 * (n - 3.0)) * (n * beta * beta + BETA_DELTA * BETA_DELTA)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn order_function_and_its_derivative_agree() {
        for n in [2.0 / 3.0, 1.0, 1.5] {
            for b in [1e-8f64, 1e-4, 0.3, 1.0] {
                let h = 1e-7 * b.max(1e-6);
                let fd = (f_order(b + h, n) - f_order(b - h, n)) / (2.0 * h);
                let an = df_order(b, n);
                assert!(
                    (fd - an).abs() <= 1e-5 * an.abs().max(1.0),
                    "n {n} b {b}: {fd} vs {an}"
                );
            }
        }
    }
}
