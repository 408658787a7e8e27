//! The reaction of a controller to the distances (Sec. VIII, after the paper's ref. [7], Flacco,
//! Kröger, De Luca, Khatib, ICRA 2012): a repulsive velocity for the end effector along
//! `-V_mean` of eq. (11), and the other control points' distances as constraints on how fast
//! each may approach what it sees.
//!
//! Sec. VIII says only that the end effector gets "a repulsive velocity" and that the other points
//! "generate and impose virtual Cartesian constraints that the robot cannot violate, exploiting
//! also its redundant degrees of freedom". The constraint chosen here ([`BodyConstraint`]) is a
//! velocity damper: a point may approach along `V_mean` at most at a speed that falls linearly with
//! its clearance, to zero at `d_stop`, and must move away below it. The joint velocity is corrected
//! first in the null space of the end effector's task (the redundancy), and only where that cannot
//! satisfy the constraint at the cost of the task ([`enforce_constraints`]).

use glam::DVec3;

use crate::query::{PointResult, Status};

/// The repulsive speed law of ref. [7], `v = v_max / (1 + exp((D * 2 / rho - 1) * alpha))`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Repulsion {
    /// Largest repulsive speed (m/s), approached at `D = 0`.
    pub v_max: f64,
    /// Distance at which the speed has fallen to about `v_max / (1 + exp(alpha))` (metres): the
    /// surveillance radius of the control point.
    pub rho: f64,
    /// Steepness (dimensionless): the speed is `v_max / 2` at `D = rho / 2`.
    pub alpha: f64,
}

impl Repulsion {
    /// The repulsive speed (m/s) at distance `distance` (metres); 0 for an infinite distance.
    pub fn speed(&self, distance: f64) -> f64 {
        if distance.is_infinite() {
            return 0.0;
        }
        self.v_max / (1.0 + ((distance * 2.0 / self.rho - 1.0) * self.alpha).exp())
    }

    /// The repulsive velocity (m/s, world) for one control point's answer: [`Self::speed`] of its
    /// distance along `-V_mean` normalized. A point whose answer has no direction (nothing within
    /// `rho`, or a distance that does not come from a search: [`Status::is_evaluated`]) gets none;
    /// [`needs_stop`] tells the controller when that means it must not move.
    pub fn velocity(&self, r: &PointResult) -> DVec3 {
        let n = r.direction.length();
        if !r.status.is_evaluated() || !(n > 1e-12) {
            return DVec3::ZERO;
        }
        -r.direction / n * self.speed(r.distance)
    }
}

/// Whether an answer leaves the controller no safe direction: a point the grid cannot answer for
/// (outside the view or the grid: distance 0), or an obstacle nearer than `d_stop` (metres, from the
/// point) with no direction. Safe by construction: the robot stops rather than guess.
pub fn needs_stop(r: &PointResult, d_stop: f64) -> bool {
    !r.status.is_evaluated() || (r.distance < d_stop && !(r.direction.length() > 1e-12))
}

/// A control point's constraint: its velocity along the unit direction toward the obstacles
/// (`V_mean` normalized) may not exceed [`BodyConstraint::allowed_speed`] of its clearance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyConstraint {
    /// Clearance (metres: distance minus the point's radius) below which the point must move away.
    pub d_stop: f64,
    /// Clearance (metres) from which on the constraint is inactive.
    pub d_influence: f64,
    /// Approach speed allowed at `d_influence`, and retreat speed demanded at clearance
    /// `2 d_stop - d_influence` and below (m/s).
    pub v_limit: f64,
}

impl BodyConstraint {
    /// Largest allowed speed toward the obstacles (m/s) at clearance `clearance` (metres):
    /// linear from `v_limit` at `d_influence` to 0 at `d_stop`, negative (a retreat) below,
    /// clamped to `[-v_limit, v_limit]`; `None` at or beyond `d_influence`.
    pub fn allowed_speed(&self, clearance: f64) -> Option<f64> {
        if !(clearance < self.d_influence) {
            return None;
        }
        let s = (clearance - self.d_stop) / (self.d_influence - self.d_stop);
        Some((s * self.v_limit).clamp(-self.v_limit, self.v_limit))
    }
}

/// One linear constraint on the joint velocity `qdot` (rad/s): `row . qdot <= bound`, with `row`
/// the point's Jacobian projected on its unit direction toward the obstacles (m/rad) and `bound`
/// the allowed speed (m/s).
#[derive(Clone, Debug, PartialEq)]
pub struct Constraint {
    pub row: Vec<f64>,
    pub bound: f64,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Makes `qdot` satisfy every constraint (up to `1e-9` m/s), by cyclic projection onto each
/// violated half-space (a few sweeps). Each correction moves along `null * row` first, the row
/// projected into the null space of the task (`null`: the n x n projector `I - J^+ J`, row-major),
/// so that the task is kept where the redundancy allows; where it does not (the projected row is
/// shorter than a tenth of the row), along `row` itself, at the task's cost.
pub fn enforce_constraints(qdot: &mut [f64], constraints: &[Constraint], null: &[f64]) {
    let n = qdot.len();
    for _ in 0..20 {
        let mut worst = 0.0f64;
        for c in constraints {
            let excess = dot(&c.row, qdot) - c.bound;
            if !(excess > 1e-9) {
                continue;
            }
            worst = worst.max(excess);
            let projected: Vec<f64> = (0..n).map(|i| dot(&null[i * n..(i + 1) * n], &c.row)).collect();
            let direction =
                if dot(&projected, &projected) > 0.01 * dot(&c.row, &c.row) { projected } else { c.row.clone() };
            let gain = dot(&c.row, &direction);
            if !(gain > 1e-12) {
                continue;
            }
            for (q, d) in qdot.iter_mut().zip(&direction) {
                *q -= excess / gain * d;
            }
        }
        if worst <= 1e-9 {
            return;
        }
    }
}

/// Whether `r` reports something within its surveillance radius (for plots and logs).
pub fn sees_obstacle(r: &PointResult) -> bool {
    r.status == Status::Obstacle
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAW: Repulsion = Repulsion { v_max: 0.8, rho: 0.4, alpha: 6.0 };

    fn exact(d: f64) -> f64 {
        0.8 / (1.0 + ((d * 2.0 / 0.4 - 1.0) * 6.0).exp())
    }

    #[test]
    fn speed_is_the_formula_of_ref_7() {
        assert!((LAW.speed(0.0) - 0.8 / (1.0 + (-6.0f64).exp())).abs() < 1e-15);
        assert!((LAW.speed(0.2) - 0.4).abs() < 1e-15, "v_max / 2 at rho / 2");
        assert!((LAW.speed(0.4) - 0.8 / (1.0 + 6.0f64.exp())).abs() < 1e-15);
        assert_eq!(LAW.speed(f64::INFINITY), 0.0);
    }

    #[cfg(feature = "scene")]
    #[test]
    fn speed_matches_the_formula_at_random_distances() {
        let mut rng = crate::scene::rng::SplitMix64::new(7);
        for _ in 0..100 {
            let d = rng.range(0.0, 0.6);
            assert!((LAW.speed(d) - exact(d)).abs() < 1e-15);
        }
    }

    #[test]
    fn speed_falls_with_distance() {
        let speeds: Vec<f64> = (0..=100).map(|i| LAW.speed(i as f64 * 0.006)).collect();
        assert!(speeds.windows(2).all(|w| w[1] < w[0]));
        assert!(speeds[0] < 0.8 && *speeds.last().unwrap() > 0.0);
    }

    fn result(distance: f64, direction: DVec3, status: Status) -> PointResult {
        PointResult { distance, direction, count: 1, nearest: None, status }
    }

    #[test]
    fn velocity_points_away_from_the_obstacles() {
        let v = LAW.velocity(&result(0.2, DVec3::new(0.0, 0.5, 0.0), Status::Obstacle));
        assert!((v - DVec3::new(0.0, -0.4, 0.0)).length() < 1e-15);
        assert_eq!(LAW.velocity(&result(0.0, DVec3::ZERO, Status::OutsideView)), DVec3::ZERO);
        assert!(needs_stop(&result(0.0, DVec3::ZERO, Status::OutsideView), 0.05));
        assert!(!needs_stop(&result(0.2, DVec3::X, Status::Obstacle), 0.05));
        assert!(needs_stop(&result(0.01, DVec3::ZERO, Status::Unmonitored), 0.05));
    }

    #[test]
    fn allowed_speed_is_a_damper() {
        let c = BodyConstraint { d_stop: 0.05, d_influence: 0.15, v_limit: 0.2 };
        assert_eq!(c.allowed_speed(0.15), None);
        assert!((c.allowed_speed(0.10).unwrap() - 0.1).abs() < 1e-15);
        assert!(c.allowed_speed(0.05).unwrap().abs() < 1e-15);
        assert!((c.allowed_speed(-1.0).unwrap() + 0.2).abs() < 1e-15);
    }

    #[test]
    fn constraints_hold_and_keep_the_task_where_redundancy_allows() {
        // Two joints, a task on joint 0 only (null space: joint 1). A constraint on 0.6 q0 + 0.8 q1
        // is met by joint 1 alone; a constraint on q0 alone must give up some of the task.
        let null = [0.0, 0.0, 0.0, 1.0];
        let mut qdot = [1.0, 0.0];
        let c = [Constraint { row: vec![0.6, 0.8], bound: 0.2 }];
        enforce_constraints(&mut qdot, &c, &null);
        assert!(dot(&c[0].row, &qdot) <= 0.2 + 1e-9);
        assert!((qdot[0] - 1.0).abs() < 1e-12, "the task's joint is untouched: {qdot:?}");
        let c = [Constraint { row: vec![1.0, 0.0], bound: 0.3 }];
        enforce_constraints(&mut qdot, &c, &null);
        assert!((qdot[0] - 0.3).abs() < 1e-9);
    }
}
