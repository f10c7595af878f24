//! # companion — the MAVLink bridge of a companion computer
//!
//! A companion computer beside each autopilot runs the onboard decision and flies it through
//! MAVLink 2 (the `mavlink` crate, common dialect): it reads its own vehicle's and the
//! partners' positions (`LOCAL_POSITION_NED`, or `GLOBAL_POSITION_INT` around a stated origin)
//! by system id, builds the UAV's `LocalView`, decides with `onboard::decide`, and sends the
//! move as a `SET_POSITION_TARGET_LOCAL_NED` velocity setpoint; it sends heartbeats and
//! answers `TIMESYNC` requests. A partner that falls silent for the loss timeout is a lost
//! partner: it leaves the view (before that its last report stays, older each slot, and the
//! masks widen its margin by the distance it may have flown). Garbage, messages of other
//! dialects and CRC failures are ignored and counted ([`mav::Counters`]), never a panic.
//!
//! **Conventions.**
//! - Frames: the scenario's area frame has x east and y north, in metres from the area's
//!   south-west corner; the autopilots' local NED origin is placed there, so a NED position
//!   (north, east) is the area point (east, north) ([`frames`]).
//! - Time: slot t of a vehicle's report is its `time_boot_ms` / (τ · 1000), rounded; the
//!   vehicles' clocks are taken as synchronized (what `TIMESYNC` is for). A decision is made
//!   when the own vehicle's position for a new slot arrives.
//! - The GT side of the view (ages, queues, positions of the ground terminals) comes from the
//!   mission's data link, not from MAVLink. Here it is read from views recorded by the
//!   simulator (`host-sim run --dump-views`), so that the bridge can be checked against the
//!   simulator decision for decision (`scripts/mavlink-check.sh`, pymavlink as the autopilots).

pub mod bridge;
pub mod frames;
pub mod mav;
pub mod vehicles;
