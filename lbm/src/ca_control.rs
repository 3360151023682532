//! Capillary-number control: the body force of a two-phase run adjusted between checks until
//! Ca = μ_n u_t/σ (u_t the total superficial velocity along the force) reaches a target.
//!
//! **Rule.** The force is changed only once the flow has settled at the current force (u_t
//! changing by less than [`CaControl::settle`] between two checks), and then multiplicatively,
//! F ← F·(Ca*/Ca)^γ with the factor bounded to [1/[`CaControl::max_factor`],
//! [`CaControl::max_factor`]]. With u_t ∝ F (creeping flow at a fixed fluid distribution) one
//! update with γ = 1 lands on the target; when an update overshoots (the error changes sign) γ is
//! halved, so the force steps shrink and the force converges for any monotone response instead
//! of overshooting and undershooting forever.
//!
//! **Unreachable targets.** Spurious currents at the interfaces and capillary-held fluid add a
//! flow that does not scale with the force. The response d ln Ca / d ln F is measured from the
//! first settled state of the current approach (the updates since the error last changed sign)
//! to the latest, once the force has moved by at least [`MIN_SPAN`] from it. When it falls under
//! [`MIN_RESPONSE`] at two updates in a row while Ca is above the target, or the settled Ca is
//! not positive, the target is below what the run can resolve: the controller stops, keeps the
//! last force, and says so. (Below the target, more force always moves a connected flow more, so
//! a weak response there is the fluids rearranging, and the force keeps rising within its bound.)
//! Both the span and the repeat are there because the fluids rearrange while the force is tuned:
//! near the target the force steps are small, and a drift of Ca at a fixed force between two
//! such steps reads as no response at all, though the target is reachable.
//!
//! ```
//! use rockvox_lbm::ca_control::{CaControl, Controller, Decision};
//! // A linear response Ca = 2F: from F = 1 the target 0.5 is reached in one update.
//! let mut c = Controller::new(CaControl { target: 0.5, ..Default::default() }, 1.0);
//! assert_eq!(c.update(2.0, true), Decision::Force(0.25));
//! assert_eq!(c.update(0.5, true), Decision::Reached);
//! ```

use crate::error::{fail, Result};
use serde::Serialize;

/// The response d ln Ca / d ln F under which a target counts as unreachable (a linear flow has 1).
pub const MIN_RESPONSE: f64 = 0.3;

/// The force ratio over which the response is measured: a drift of Ca at a fixed force is
/// small against the change a ×1.5 force makes in a flow that responds.
pub const MIN_SPAN: f64 = 1.5;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct CaControl {
    /// The target capillary number μ_n u_t/σ.
    pub target: f64,
    /// Reached when |Ca/target − 1| is under this.
    pub tolerance: f64,
    /// The largest factor one update changes the force by.
    pub max_factor: f64,
    /// The flow has settled when u_t changes by less than this (relative) between two checks.
    pub settle: f64,
}

impl Default for CaControl {
    fn default() -> Self {
        CaControl { target: 1e-4, tolerance: 0.05, max_factor: 4.0, settle: 0.01 }
    }
}

impl CaControl {
    pub fn check(&self) -> Result<()> {
        if !(self.target > 0.0 && self.target.is_finite()) {
            fail!(Parameter, "target capillary number {}: must be positive", self.target);
        }
        if !(self.tolerance > 0.0 && self.tolerance < 1.0 && self.max_factor > 1.0 && self.settle > 0.0) {
            fail!(Parameter, "Ca control: tolerance {} must be in (0, 1), max_factor {} above 1, settle {} positive", self.tolerance, self.max_factor, self.settle);
        }
        Ok(())
    }
}

/// What the controller says after a check.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(tag = "decision", rename_all = "snake_case")]
pub enum Decision {
    /// The flow has not settled at the current force: wait.
    Wait,
    /// Run on at this force.
    Force(f64),
    /// Ca is within the tolerance of the target at the current force.
    Reached,
    /// The target cannot be reached (see the module's notes); the force stays.
    Unreachable,
}

/// The controller's state; [`Controller::update`] after each check.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct Controller {
    pub control: CaControl,
    pub force: f64,
    gain: f64,
    /// The last settled (force, Ca) at which the force was changed.
    last: Option<(f64, f64)>,
    /// The first settled (force, Ca) of the current approach, which the response is measured from.
    #[serde(default)]
    anchor: Option<(f64, f64)>,
    /// Consecutive updates whose response was under [`MIN_RESPONSE`].
    #[serde(default)]
    weak: u32,
    pub updates: u32,
    pub unreachable: bool,
}

impl Controller {
    /// Starting at force magnitude `force`.
    pub fn new(control: CaControl, force: f64) -> Self {
        Controller { control, force, gain: 1.0, last: None, anchor: None, weak: 0, updates: 0, unreachable: false }
    }

    /// Given the check's Ca and whether the flow has settled at the current force.
    pub fn update(&mut self, ca: f64, settled: bool) -> Decision {
        if self.unreachable {
            return Decision::Unreachable;
        }
        if !settled {
            return Decision::Wait;
        }
        let c = &self.control;
        if ca > 0.0 && (ca / c.target - 1.0).abs() < c.tolerance {
            return Decision::Reached;
        }
        if !(ca > 0.0) {
            self.unreachable = true;
            return Decision::Unreachable;
        }
        if let Some((_, ca0)) = self.last {
            // An overshoot: the error changed sign since the last update; a new approach starts.
            if (ca0 - c.target).signum() != (ca - c.target).signum() {
                self.gain *= 0.5;
                self.anchor = None;
                self.weak = 0;
            }
        }
        match self.anchor {
            None => self.anchor = Some((self.force, ca)),
            Some((f0, ca0)) if (self.force / f0).ln().abs() >= MIN_SPAN.ln() => {
                let response = (ca / ca0).ln() / (self.force / f0).ln();
                // Only a flow above the target has a floor: from below, a weak response is the
                // fluids still rearranging (more force always moves a connected flow more).
                self.weak = if response >= MIN_RESPONSE || ca < c.target { 0 } else { self.weak + 1 };
                if self.weak >= 2 {
                    self.unreachable = true;
                    return Decision::Unreachable;
                }
            }
            Some(_) => {}
        }
        let factor = (c.target / ca).powf(self.gain).clamp(1.0 / c.max_factor, c.max_factor);
        self.last = Some((self.force, ca));
        self.force *= factor;
        self.updates += 1;
        Decision::Force(self.force)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Drive `ca(F)` to the target, every check settled.
    fn drive(target: f64, f0: f64, ca: impl Fn(f64) -> f64) -> (Decision, Controller) {
        let mut c = Controller::new(CaControl { target, ..Default::default() }, f0);
        for _ in 0..60 {
            match c.update(ca(c.force), true) {
                Decision::Force(_) => {}
                d => return (d, c),
            }
        }
        (Decision::Wait, c)
    }

    #[test]
    fn a_linear_response_converges_in_bounded_steps() {
        // Far from the target, the bounded factor takes several steps, then one lands.
        let (d, c) = drive(1e-5, 1.0, |f| 3e-2 * f);
        assert_eq!(d, Decision::Reached);
        assert!(c.updates <= 8, "{} updates", c.updates);
    }

    #[test]
    fn nonlinear_responses_converge_without_oscillating_forever() {
        // Ca ∝ F^0.5: steps on a linear model fall short and repeat; Ca ∝ F² (flow opening with
        // the force): they overshoot, and halving the gain at each sign change ends it.
        for p in [0.5, 2.0] {
            let (d, c) = drive(1e-3, 1e-2, |f| (f / 1e-2).powf(p) * 1e-2);
            assert_eq!(d, Decision::Reached, "exponent {p}: {c:?}");
            assert!(c.updates < 30, "exponent {p}: {} updates", c.updates);
        }
    }

    #[test]
    fn a_floor_below_the_target_is_detected() {
        // Spurious currents add a flow that does not scale with the force: Ca = aF + b with the
        // target under b cannot be reached; the controller says so instead of cycling.
        let (d, c) = drive(1e-6, 1e-3, |f| 1e-2 * f + 5e-6);
        assert_eq!(d, Decision::Unreachable, "{c:?}");
        assert!(c.updates < 15);
        // A flow that goes the wrong way.
        let (d, _) = drive(1e-4, 1e-3, |_| -1e-5);
        assert_eq!(d, Decision::Unreachable);
    }

    #[test]
    fn a_drifting_flow_is_not_taken_for_a_floor() {
        // The flow rearranges while the force is tuned: at a fixed force Ca falls by a third over
        // the first updates (the non-wetting paths settling, as on a drained sphere pack), each
        // check passing the settle test. Near the target the force steps are small and the drift
        // outweighs them; the target is reachable (Ca = 10F at the end) and must be reached.
        // (The controller before this test took the drift for a floor at its third update.)
        // The second flow loses more than half its conductance while the force rises (as a
        // drained 32³ pack did at S_w 0.6 with α 0.01, τ 0.7): Ca falls as the force grows.
        // (starting force, Ca/F against the update count, the force that reaches the target)
        type Plant = (f64, fn(f64) -> f64, f64);
        let plants: [Plant; 2] = [
            (4e-5, |k| 10.0 * (1.0 + 0.5 * (-k / 4.0).exp()), 4.5e-5),
            (3e-5, |k| 10.0 * (0.45 + 0.55 * (-k / 6.0).exp()), 1e-4),
        ];
        for (f0, a, f_end) in plants {
            let mut c = Controller::new(CaControl { target: 4.5e-4, ..Default::default() }, f0);
            let mut d = Decision::Wait;
            for k in 0..80 {
                // A run keeps asking after it is reached, and tunes again when Ca leaves the band.
                d = c.update(a(k as f64) * c.force, true);
                if d == Decision::Unreachable {
                    break;
                }
            }
            assert_eq!(d, Decision::Reached, "{c:?}");
            assert!((c.force / f_end - 1.0).abs() < 0.05, "{c:?}");
        }
    }

    #[test]
    fn a_floor_just_under_the_target_is_detected() {
        // The target 10 % under the floor: each update's force step is small, but the force
        // keeps falling and Ca does not follow.
        let (d, c) = drive(4.5e-6, 1e-3, |f| 1e-3 * f + 5e-6);
        assert_eq!(d, Decision::Unreachable, "{c:?}");
    }

    #[test]
    fn nothing_changes_until_the_flow_settles() {
        let mut c = Controller::new(CaControl::default(), 1e-4);
        assert_eq!(c.update(1.0, false), Decision::Wait);
        assert_eq!(c.force, 1e-4);
    }
}
