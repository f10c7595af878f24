//! What the bridge knows of each vehicle: its last position report, by MAVLink system id.
//!
//! A report's age is counted in the bridge's own decisions since it arrived (a report counts
//! from the first decision after its arrival), not from the sender's timestamp: the vehicles'
//! boot clocks are not synchronized, and a partner whose clock runs ahead would otherwise
//! never age, one behind be lost on its first report. The sender's `time_boot_ms` only orders
//! that sender's own reports (a datagram overtaken by a newer one is dropped), and a jump back
//! of more than [`REBOOT_MS`] is a reboot, not an old report.

use std::collections::BTreeMap;

/// A jump back in a sender's `time_boot_ms` larger than this is a reboot of that autopilot.
pub const REBOOT_MS: u32 = 10_000;

/// One vehicle's last report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Report {
    /// Area-frame position x (east), m.
    pub x: f32,
    /// Area-frame position y (north), m.
    pub y: f32,
    /// The sender's `time_boot_ms`.
    pub time_ms: u32,
    /// The bridge's decisions made before it arrived.
    pub tick: u32,
}

/// Last reports by system id.
#[derive(Debug, Default, Clone)]
pub struct Vehicles {
    last: BTreeMap<u8, Report>,
}

impl Vehicles {
    /// Records a report; one older than the sender's last (a datagram overtaken) is dropped,
    /// unless the sender's clock went back by more than [`REBOOT_MS`] (it rebooted).
    pub fn report(&mut self, sysid: u8, r: Report) {
        match self.last.get(&sysid) {
            Some(prev) if r.time_ms < prev.time_ms && prev.time_ms - r.time_ms <= REBOOT_MS => {}
            _ => {
                self.last.insert(sysid, r);
            }
        }
    }

    /// The last report of `sysid`.
    pub fn last(&self, sysid: u8) -> Option<Report> {
        self.last.get(&sysid).copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_overtaken_report_is_dropped_a_reboot_is_not() {
        let mut v = Vehicles::default();
        let r = |time_ms, tick| Report {
            x: time_ms as f32,
            y: 0.0,
            time_ms,
            tick,
        };
        v.report(2, r(5000, 4));
        v.report(2, r(4000, 5));
        assert_eq!(v.last(2), Some(r(5000, 4)), "overtaken");
        v.report(2, r(6000, 5));
        assert_eq!(v.last(2), Some(r(6000, 5)));
        v.report(2, r(20_000, 6));
        v.report(2, r(20_000 - REBOOT_MS - 1, 7));
        assert_eq!(v.last(2), Some(r(20_000 - REBOOT_MS - 1, 7)), "rebooted");
        assert_eq!(v.last(3), None);
    }
}
