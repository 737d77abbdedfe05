//! Pedestrians: they walk a polyline (sidewalk, then across a crosswalk, then away). At the
//! kerb they wait until their signal allows it (signalised crosswalks) and every approaching
//! vehicle, the expert included, can still stop comfortably; once on the crosswalk they keep
//! walking and vehicles give way.

use super::View;
use soe_scenario::geometry::{Point, cumulative_lengths, interpolate_polyline};

/// Where a pedestrian is in its walk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PedState {
    /// Walking along the sidewalk.
    Walking,
    /// Waiting at the kerb.
    Waiting,
    /// On the crosswalk.
    Crossing,
}

/// A pedestrian.
#[derive(Debug, Clone)]
pub struct Pedestrian {
    /// Track id.
    pub id: u32,
    /// Box length and width (a person's footprint).
    pub size: f64,
    /// Height.
    pub height: f64,
    /// The walk.
    pub pts: Vec<Point>,
    cum: Vec<f64>,
    /// Arc length walked.
    pub s: f64,
    /// Walking speed, m/s.
    pub speed: f64,
    /// `(crosswalk, kerb arc length, far kerb arc length)` when the walk crosses one.
    pub cross: Option<(usize, f64, f64)>,
    /// State.
    pub state: PedState,
    /// Still on the map.
    pub alive: bool,
    /// Waits at the kerb until the ego's front is within this distance of the crosswalk
    /// (then crosses as soon as it is safe): a scripted pedestrian.
    pub wait_for_ego: Option<f64>,
}

impl Pedestrian {
    /// A pedestrian walking `pts` at `speed`, crossing crosswalk `cw` between its vertices 1
    /// and 2 when given.
    pub fn new(id: u32, pts: Vec<Point>, speed: f64, cw: Option<usize>, size: f64) -> Self {
        let cum = cumulative_lengths(&pts);
        let cross = cw.and_then(|c| Some((c, *cum.get(1)?, *cum.get(2)?)));
        Self {
            id,
            size,
            height: 1.5 + size * 0.4,
            pts,
            cum,
            s: 0.0,
            speed,
            cross,
            state: PedState::Walking,
            alive: true,
            wait_for_ego: None,
        }
    }

    /// Position and heading.
    pub fn pose(&self) -> soe_scenario::Pose {
        interpolate_polyline(&self.pts, &self.cum, self.s)
    }

    /// Velocity (zero while waiting).
    pub fn velocity(&self) -> Point {
        if self.state == PedState::Waiting || !self.alive {
            return Point::ZERO;
        }
        self.pose().direction() * self.speed
    }

    /// Whether the pedestrian may step onto its crosswalk now.
    pub fn may_cross(&self, view: &View<'_>) -> bool {
        let Some((cw, a, b)) = self.cross else { return true };
        let meta = &view.net.smap.crosswalks[cw];
        if let Some(g) = meta.walk_group {
            let need = (b - a) / self.speed + 2.0;
            if view.net.plan.green_left(g, view.t) < need {
                return false;
            }
        }
        if let Some(d) = self.wait_for_ego {
            let ego_near =
                view.movers.iter().filter(|m| m.who == super::bodies::Who::Ego).any(|m| {
                    // Within the chosen distance, but never closer than what the gap rule
                    // below needs (else a fast ego would never be let through first).
                    let reach = d.max(m.v * m.v / (2.0 * 2.2) + 0.8 * m.v + 10.0);
                    m.crossings
                        .iter()
                        .any(|&(c, ca, cb)| c == cw && (m.s_rear > cb || ca - m.s_front < reach))
                });
            if !ego_near {
                return false;
            }
        }
        view.movers.iter().all(|m| {
            m.crossings.iter().filter(|c| c.0 == cw).all(|&(_, ca, cb)| {
                if m.s_rear > cb {
                    return true;
                }
                if m.s_front > ca - 0.5 {
                    return false;
                }
                let d = ca - m.s_front;
                m.v < 0.2 && d > 1.5 || d > m.v * m.v / (2.0 * 2.2) + 0.8 * m.v + 3.0
            })
        })
    }

    /// Whether someone stands or walks just ahead (within a step and a body), so that this
    /// pedestrian waits behind rather than walking into them; head-on walkers pass.
    pub fn held_by(&self, others: &[Pedestrian], me: usize, dt: f64) -> bool {
        if !self.alive || self.state == PedState::Waiting {
            return false;
        }
        let pose = self.pose();
        let dir = pose.direction();
        others.iter().enumerate().any(|(j, o)| {
            if j == me || !o.alive {
                return false;
            }
            let d = o.pose().point() - pose.point();
            let ahead = d.dot(dir);
            let lateral = d.perp_dot(dir).abs();
            let oncoming = o.velocity().dot(dir) < -0.2;
            !oncoming
                && ahead > 0.0
                && ahead < self.speed * dt + 0.5 * (self.size + o.size) + 0.3
                && lateral < 0.5 * (self.size + o.size) + 0.1
        })
    }

    /// Advances by `dt`; `go` is this step's answer of [`Pedestrian::may_cross`], `held`
    /// that of [`Pedestrian::held_by`].
    pub fn advance(&mut self, go: bool, held: bool, dt: f64) {
        if !self.alive || held {
            return;
        }
        let end = self.cum.last().copied().unwrap_or(0.0);
        match (self.state, self.cross) {
            (PedState::Walking, Some((_, a, b))) if self.s < b => {
                self.s = (self.s + self.speed * dt).min(a);
                if self.s >= a {
                    self.state = PedState::Waiting;
                }
            }
            (PedState::Waiting, _) if go => self.state = PedState::Crossing,
            (PedState::Waiting, _) => {}
            (PedState::Crossing, Some((_, _, b))) => {
                self.s += self.speed * dt;
                if self.s >= b {
                    self.state = PedState::Walking;
                }
            }
            _ => self.s += self.speed * dt,
        }
        if self.s >= end {
            self.alive = false;
        }
    }

    /// Whether the pedestrian is on (or stepping onto) its crosswalk.
    pub fn on_crosswalk(&self, cw: usize) -> bool {
        self.alive && self.state == PedState::Crossing && self.cross.is_some_and(|c| c.0 == cw)
    }
}
