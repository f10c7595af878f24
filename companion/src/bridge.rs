//! One UAV's decision from what its companion computer knows: the recorded view of the
//! mission's data (GTs, energy), its own position and its partners' as the autopilots report
//! them.

use crate::vehicles::Vehicles;
use onboard::view::{LocalView, Neighbor};

/// Which system id flies which UAV, and when a silent partner is lost.
#[derive(Debug, Clone)]
pub struct Swarm {
    /// The system id of UAV u at index u.
    pub sysids: Vec<u8>,
    /// The UAV this companion decides for.
    pub own: u8,
    /// Decisions without a report after which a partner is lost (leaves the view).
    pub loss_slots: u32,
}

impl Swarm {
    /// The system id of UAV `uav`.
    pub fn sysid(&self, uav: u8) -> Option<u8> {
        self.sysids.get(usize::from(uav)).copied()
    }

    /// The UAV a system id flies.
    pub fn uav(&self, sysid: u8) -> Option<u8> {
        self.sysids
            .iter()
            .position(|&s| s == sysid)
            .and_then(|u| u8::try_from(u).ok())
    }

    /// `base` (the mission's data for this UAV) with the own position and the neighbours taken
    /// from the autopilots' reports, for the bridge's decision number `tick` (from 0): a
    /// partner heard within the loss timeout is at its last reported position, `age_slots`
    /// the decisions since it arrived; one silent for longer, or never heard, is not in the
    /// view. The own position is the own vehicle's last report.
    pub fn view(&self, base: &LocalView, tick: u32, vehicles: &Vehicles) -> LocalView {
        let mut v = base.clone();
        v.id = self.own;
        if let Some(me) = self.sysid(self.own).and_then(|s| vehicles.last(s)) {
            (v.x, v.y) = (me.x, me.y);
        }
        v.neighbors.clear();
        for (uav, &sysid) in self.sysids.iter().enumerate() {
            let Ok(id) = u8::try_from(uav) else { break };
            if id == self.own {
                continue;
            }
            let Some(r) = vehicles.last(sysid) else {
                continue;
            };
            let age = tick.saturating_sub(r.tick);
            if age > self.loss_slots {
                continue;
            }
            let n = Neighbor {
                id,
                x: r.x,
                y: r.y,
                age_slots: u16::try_from(age).unwrap_or(u16::MAX),
            };
            // At most MAX_UAV − 1 neighbours: a longer swarm list is refused at start.
            let _ = v.neighbors.push(n);
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::vehicles::Report;

    #[test]
    fn partners_come_from_the_reports_and_leave_when_silent() {
        let swarm = Swarm {
            sysids: vec![1, 2, 3],
            own: 0,
            loss_slots: 3,
        };
        let mut base = LocalView::new(0, 10.0, 20.0, 5e4);
        base.neighbors
            .push(Neighbor {
                id: 1,
                x: 0.0,
                y: 0.0,
                age_slots: 9,
            })
            .unwrap();
        let mut v = Vehicles::default();
        // Arrived before decisions 7 (own), 6 and 3; the senders' clocks are unrelated.
        let at = |x: f32, tick: u32| Report {
            x,
            y: x + 1.0,
            time_ms: 99_000 - 1000 * tick,
            tick,
        };
        v.report(1, at(100.0, 7));
        v.report(2, at(200.0, 6));
        v.report(3, at(300.0, 3));
        let view = swarm.view(&base, 7, &v);
        assert_eq!((view.x, view.y), (100.0, 101.0));
        // UAV 1 a slot old; UAV 2 silent for 4 slots: lost.
        assert_eq!(view.neighbors.len(), 1);
        assert_eq!(
            view.neighbors[0],
            Neighbor {
                id: 1,
                x: 200.0,
                y: 201.0,
                age_slots: 1
            }
        );
        assert_eq!(view.energy_j, 5e4);
        assert_eq!(swarm.uav(3), Some(2));
        assert_eq!(swarm.uav(9), None);
        // Not yet heard from: not in the view, the own position the recorded one.
        let none = swarm.view(&base, 7, &Vehicles::default());
        assert!(none.neighbors.is_empty());
        assert_eq!((none.x, none.y), (10.0, 20.0));
    }
}
