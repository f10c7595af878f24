//! What the bridge knows of each vehicle: its last position report, by MAVLink system id.

use std::collections::BTreeMap;

/// One vehicle's last report.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Report {
    /// Area-frame position x (east), m.
    pub x: f32,
    /// Area-frame position y (north), m.
    pub y: f32,
    /// The slot of the report (its `time_boot_ms` in slots).
    pub slot: u32,
}

/// Last reports by system id.
#[derive(Debug, Default, Clone)]
pub struct Vehicles {
    last: BTreeMap<u8, Report>,
}

impl Vehicles {
    /// Records a report; an older one than the last kept (a datagram overtaken) is dropped.
    pub fn report(&mut self, sysid: u8, r: Report) {
        match self.last.get(&sysid) {
            Some(prev) if prev.slot > r.slot => {}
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
    fn an_overtaken_report_is_dropped() {
        let mut v = Vehicles::default();
        let r = |slot| Report {
            x: slot as f32,
            y: 0.0,
            slot,
        };
        v.report(2, r(5));
        v.report(2, r(4));
        assert_eq!(v.last(2), Some(r(5)));
        v.report(2, r(6));
        assert_eq!(v.last(2), Some(r(6)));
        assert_eq!(v.last(3), None);
    }
}
