//! The time step of a scene and its stability check.
//!
//! The step is SPEC's `tcol / tcol_steps` (or a fixed `dt_s`) for the lightest body pair; it
//! must stay below the integrator's stability limit, taken from the *undamped* collision time
//! of one contact spring `kn/2` between the lightest pair. One physical contact is one spring's
//! stiffness since capsule-pair contacts of a body pair are merged (issue 12; before, a touch
//! at a cap shared by four capsules was four springs in parallel and needed half the step):
//! the weights of the members of one touch sum to 1, and two members half one touch and half
//! two weigh less than two separate contacts ([`crate::dem::sim::merge`]).

use super::BodySpec;
use super::profile::SceneConfig;
use crate::dem::law::ContactLaw;
use crate::error::{Error, Result};

/// Derived numbers of a scene.
#[derive(Clone, Copy, Debug)]
pub struct TimeStep {
    pub dt_s: f64,
    pub tcol_s: f64,
    pub dt_stable_max_s: f64,
}

/// The time step of a scene for its lightest body pair, with the stability check.
pub fn time_step(cfg: &SceneConfig, spec: &BodySpec) -> Result<TimeStep> {
    time_step_with(cfg, spec, &cfg.law(), cfg.time.dt_s)
}

/// The time step of the scene's bodies under `law` (the load phase raises the stiffness), with
/// a fixed step `dt_fixed_s` when given.
pub fn time_step_with(
    cfg: &SceneConfig,
    spec: &BodySpec,
    law: &ContactLaw,
    dt_fixed_s: Option<f64>,
) -> Result<TimeStep> {
    let mmin = spec
        .templates
        .iter()
        .map(|t| t.mass_kg)
        .fold(f64::INFINITY, f64::min)
        * (1.0 - cfg.particles.polydispersity).powi(3);
    let tcol = law.tcol_s(0.5 * mmin);
    // SPEC's tcol grows as 1/sqrt(1 − ηn²) with the damping, but damping does not make an
    // explicit step any more stable (the spring's frequency is unchanged and the dashpot adds
    // its own limit): near ηn = 1 the damped tcol is 20× the undamped one and a step of tcol/5
    // blows up (tests/it/robustness_extremes.rs). The limit is therefore taken from the undamped
    // contact, which is never longer.
    let tcol_undamped = ContactLaw { eta_n: 0.0, ..*law }.tcol_s(0.5 * mmin);
    let dt_max = tcol_undamped * cfg.time.integrator.stable_tcol_fraction();
    let dt = dt_fixed_s.unwrap_or(tcol / cfg.time.tcol_steps);
    if dt > dt_max {
        return Err(Error::input(
            "[time] dt_s",
            format!(
                "{dt:.3e} s is above the stability limit {dt_max:.3e} s of {} (tcol = {tcol:.3e} s for the lightest pair, {tcol_undamped:.3e} s undamped; the limit is the undamped tcol × {:.3})",
                cfg.time.integrator.name(),
                cfg.time.integrator.stable_tcol_fraction()
            ),
            format!(
                "use dt_s <= {:.3e} s (SPEC: tcol/20 = {:.3e} s{}), or raise the particle mass / lower kn",
                dt_max,
                tcol / 20.0,
                if tcol / 20.0 > dt_max {
                    ", too long here: the damping stretches tcol"
                } else {
                    ""
                }
            ),
        ));
    }
    Ok(TimeStep {
        dt_s: dt,
        tcol_s: tcol,
        dt_stable_max_s: dt_max,
    })
}
