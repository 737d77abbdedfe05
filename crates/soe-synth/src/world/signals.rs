//! Fixed-time signal plans: each group has a green window in a repeating cycle, followed by
//! yellow; the rest of the cycle is red. Two-phase plans with an all-red clearance between
//! the phases are what the junctions use.

use soe_scenario::LightStatus;

/// One group's timing within the cycle, seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroupTiming {
    /// Green onset within the cycle.
    pub green_start: f64,
    /// Green duration.
    pub green: f64,
    /// Yellow duration (after green).
    pub yellow: f64,
}

/// A fixed-time plan.
#[derive(Debug, Clone, PartialEq)]
pub struct SignalPlan {
    /// Cycle length, s.
    pub cycle: f64,
    /// Shift of world time into the cycle, s.
    pub offset: f64,
    /// Per group.
    pub groups: Vec<GroupTiming>,
}

impl SignalPlan {
    /// Two phases: group 0 green for `g0`, yellow, all-red; then group 1 likewise.
    pub fn two_phase(g0: f64, g1: f64, yellow: f64, all_red: f64, offset: f64) -> Self {
        let second = g0 + yellow + all_red;
        Self {
            cycle: second + g1 + yellow + all_red,
            offset,
            groups: vec![
                GroupTiming { green_start: 0.0, green: g0, yellow },
                GroupTiming { green_start: second, green: g1, yellow },
            ],
        }
    }

    fn phase(&self, group: u32, t: f64) -> Option<(f64, GroupTiming)> {
        let g = *self.groups.get(group as usize)?;
        let tau = (t + self.offset - g.green_start).rem_euclid(self.cycle);
        Some((tau, g))
    }

    /// The status of `group` at world time `t` (unknown groups are green: no light).
    pub fn status(&self, group: u32, t: f64) -> LightStatus {
        match self.phase(group, t) {
            None => LightStatus::Green,
            Some((tau, g)) if tau < g.green => LightStatus::Green,
            Some((tau, g)) if tau < g.green + g.yellow => LightStatus::Yellow,
            Some(_) => LightStatus::Red,
        }
    }

    /// Seconds of green left at `t` (0 when not green).
    pub fn green_left(&self, group: u32, t: f64) -> f64 {
        match self.phase(group, t) {
            Some((tau, g)) if tau < g.green => g.green - tau,
            Some(_) => 0.0,
            None => f64::INFINITY,
        }
    }

    /// Seconds until the light turns red (0 when red now).
    pub fn until_red(&self, group: u32, t: f64) -> f64 {
        match self.phase(group, t) {
            Some((tau, g)) if tau < g.green + g.yellow => g.green + g.yellow - tau,
            Some(_) => 0.0,
            None => f64::INFINITY,
        }
    }

    /// Seconds until the next green onset (0 when green now).
    pub fn until_green(&self, group: u32, t: f64) -> f64 {
        match self.phase(group, t) {
            Some((tau, g)) if tau < g.green => 0.0,
            Some((tau, _)) => self.cycle - tau,
            None => 0.0,
        }
    }

    /// The offset that makes `group` turn green at world time `t_green`.
    pub fn offset_for_green_at(&self, group: u32, t_green: f64) -> f64 {
        let gs = self.groups.get(group as usize).map_or(0.0, |g| g.green_start);
        (gs - t_green).rem_euclid(self.cycle)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_phase_cycle() {
        let mut p = SignalPlan::two_phase(20.0, 15.0, 3.0, 2.0, 0.0);
        assert_eq!(p.cycle, 45.0);
        assert_eq!(p.status(0, 1.0), LightStatus::Green);
        assert_eq!(p.status(0, 21.0), LightStatus::Yellow);
        assert_eq!(p.status(0, 24.0), LightStatus::Red);
        assert_eq!(p.status(1, 24.0), LightStatus::Red);
        assert_eq!(p.status(1, 26.0), LightStatus::Green);
        assert_eq!(p.status(1, 41.5), LightStatus::Yellow);
        assert!((p.until_red(0, 10.0) - 13.0).abs() < 1e-9);
        assert!((p.until_green(1, 10.0) - 15.0).abs() < 1e-9);
        p.offset = p.offset_for_green_at(1, 7.0);
        assert_eq!(p.status(1, 6.9), LightStatus::Red);
        assert_eq!(p.status(1, 7.05), LightStatus::Green);
    }
}
