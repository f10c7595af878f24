//! # companion — the MAVLink bridge of a companion computer
//!
//! A companion computer beside each autopilot runs the onboard decision and flies it through
//! MAVLink 2 (the `mavlink` crate, common dialect): it reads its own vehicle's and the
//! partners' positions (`LOCAL_POSITION_NED`, or `GLOBAL_POSITION_INT` around a stated origin)
//! by system id, builds the UAV's `LocalView`, decides with `onboard::decide` under the
//! liveness monitor as the shipped runtime flies (`onboard::monitor`), and sends the move as a
//! `SET_POSITION_TARGET_LOCAL_NED` velocity setpoint, streamed until the next decision; it
//! sends heartbeats and answers `TIMESYNC` requests. A partner that falls silent for the loss
//! timeout is a lost partner: it leaves the view (before that its last report stays, older
//! each slot, and the masks widen its margin by the distance it may have flown), and the
//! monitor hands the slots to the rule prior while it is lost. Garbage, messages of other
//! dialects and CRC failures are ignored and counted ([`mav::Counters`]), never a panic.
//!
//! **Conventions.**
//! - Frames: the scenario's area frame has x east and y north, in metres from the area's
//!   south-west corner; the autopilots' local NED origin is placed there, so a NED position
//!   (north, east) is the area point (east, north) ([`frames`]).
//! - Time: the own autopilot's clock sets the slots (slot t starts at `time_boot_ms` =
//!   (t − 1) τ · 1000); a decision is made when the own vehicle's position for a new slot
//!   arrives, with the partners' reports that arrived before it. A partner's report ages by
//!   the bridge's decisions since it arrived ([`vehicles`]), not by its sender's clock, which
//!   need not agree with the own one.
//! - The GT side of the view (ages, queues, positions of the ground terminals) comes from the
//!   mission's data link, not from MAVLink. Here it is read from views recorded by the
//!   simulator (`host-sim run --dump-views`), so that the bridge can be checked against the
//!   simulator decision for decision (`scripts/mavlink-check.sh`, pymavlink as the autopilots).

pub mod bridge;
pub mod frames;
pub mod mav;
pub mod vehicles;
