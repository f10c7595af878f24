//! The HIL link under faults, through the binary: a fake firmware on the master side of a
//! pseudo-terminal speaks the protocol (`onboard::hil`) and decides as the rule prior would,
//! but corrupts chosen replies. One corrupted reply is asked for again and the run goes on;
//! replies that stay corrupted are refused after the retries, with one line naming the UAV
//! and slot, exit 2, and the trace of the slots before kept.

use onboard::decide::decide_rule_only;
use onboard::hil::{decode, encode, Reply, Request, MAX_FRAME, PROTOCOL_VERSION};
use onboard::Params;
use serialport::{SerialPort, TTYPort};
use std::io::{Read, Write};
use std::process::Command;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Which replies the fake firmware corrupts: (slot, how many of that slot's tries); and before
/// which slot's replies it announces itself again (a board that restarted its link).
#[derive(Clone, Copy)]
struct Faults {
    slot: u32,
    tries: u32,
    ready_before: Option<u32>,
}

/// Serves one run on `port`: answers the hello with the scenario's shape, each view with the
/// rule prior's decision, and flips a byte of the replies `faults` names.
fn fake_firmware(mut port: TTYPort, faults: Faults, stop: Arc<AtomicBool>) {
    let (mut scratch, mut out) = (vec![0u8; MAX_FRAME], vec![0u8; MAX_FRAME]);
    let mut frame = Vec::new();
    let mut params: Option<Params> = None;
    let mut corrupted = 0u32;
    let mut buf = [0u8; 4096];
    while !stop.load(Ordering::Relaxed) {
        let n = match port.read(&mut buf) {
            Ok(n) => n,
            // No reader on the other side yet (EIO on a pty master), or the port's timeout.
            Err(_) => {
                std::thread::sleep(std::time::Duration::from_millis(5));
                continue;
            }
        };
        for &b in &buf[..n] {
            if b != 0 {
                frame.push(b);
                continue;
            }
            let mut f = std::mem::take(&mut frame);
            let reply = match decode::<Request>(&mut f) {
                Ok(Request::Hello { params: p, .. }) => {
                    let r = Reply::Hello {
                        version: PROTOCOL_VERSION,
                        model_crc: 0,
                        n_uav: 2,
                        n_gt: 20,
                        n_int: p.intervals.len() as u16,
                        hidden: 128,
                        obs_layout: 3,
                        net_kind: 0,
                    };
                    params = Some(p);
                    r
                }
                Ok(Request::Decide { slot, view }) => {
                    let p = params.as_ref().expect("hello first");
                    Reply::Decision {
                        slot,
                        uav: view.id,
                        decision: decide_rule_only(&view, p).0,
                        cycles: None,
                    }
                }
                Err(e) => panic!("the host sent a bad frame: {e:?}"),
            };
            let slot = match reply {
                Reply::Decision { slot, .. } => Some(slot),
                _ => None,
            };
            if slot.is_some() && slot == faults.ready_before {
                let ready = Reply::Ready {
                    version: PROTOCOL_VERSION,
                };
                let len = encode(&ready, &mut scratch, &mut out).unwrap();
                port.write_all(&out[..len]).unwrap();
            }
            let len = encode(&reply, &mut scratch, &mut out).unwrap();
            if slot == Some(faults.slot) && corrupted < faults.tries {
                corrupted += 1;
                // A flipped bit inside the frame (never a zero: the frame stays one frame) fails
                // its CRC.
                out[1] ^= if out[1] == 0x01 { 0x02 } else { 0x01 };
            }
            port.write_all(&out[..len]).unwrap();
        }
    }
}

/// Runs `host-sim run` against a fake firmware with `faults`; returns exit code, stderr and
/// the trace file's lines.
fn run(faults: Faults, tag: &str) -> (i32, String, Vec<String>) {
    let (master, slave) = TTYPort::pair().expect("a pseudo-terminal");
    let name = slave.name().expect("the slave's path");
    // The host opens the slave itself (exclusively): close ours.
    drop(slave);
    let stop = Arc::new(AtomicBool::new(false));
    let fw = {
        let stop = stop.clone();
        std::thread::spawn(move || fake_firmware(master, faults, stop))
    };
    let dir = std::env::temp_dir().join(format!("hs-hil-link-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let trace = dir.join("t.jsonl");
    let out = Command::new(env!("CARGO_BIN_EXE_host-sim"))
        .args(["run", "--episodes", "1", "--set", "T=5", "--monitor", "off"])
        .args(["--policy", &format!("hil:serial:{name}")])
        .arg("--trace")
        .arg(&trace)
        .output()
        .unwrap();
    stop.store(true, Ordering::Relaxed);
    fw.join().unwrap();
    let lines = std::fs::read_to_string(&trace)
        .unwrap_or_default()
        .lines()
        .map(str::to_string)
        .collect();
    let _ = std::fs::remove_dir_all(&dir);
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        lines,
    )
}

#[test]
fn a_corrupted_reply_is_asked_for_again() {
    let (code, err, lines) = run(
        Faults {
            slot: 2,
            tries: 1,
            ready_before: None,
        },
        "once",
    );
    assert_eq!(code, 0, "{err}");
    assert!(
        err.contains("1 replies failed their frame check and were asked for again"),
        "{err}"
    );
    // Header, five slots, the episode.
    assert_eq!(lines.len(), 7, "{lines:?}");
}

#[test]
fn replies_that_stay_corrupted_are_refused_with_one_line_and_the_trace_kept() {
    let (code, err, lines) = run(
        Faults {
            slot: 3,
            tries: u32::MAX,
            ready_before: None,
        },
        "always",
    );
    assert_eq!(code, 2, "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        err.contains("hil: UAV 0 at slot 3: 4 replies in a row failed their frame check"),
        "{err}"
    );
    // The header and the two slots flown before the failure.
    assert_eq!(lines.len(), 3, "{lines:?}");
    assert!(lines[0].contains("\"kind\":\"header\""), "{}", lines[0]);
    for (t, l) in lines[1..].iter().enumerate() {
        assert!(l.contains(&format!("\"t\":{}", t + 1)), "{l}");
    }
}

/// A ready frame in the middle of a run (a board that restarted its link) is no reply: it is
/// skipped, not counted as a bad frame, and the run flies every slot as without it.
#[test]
fn a_ready_frame_mid_run_is_skipped() {
    let clean = Faults {
        slot: 0,
        tries: 0,
        ready_before: None,
    };
    let (code, err, plain) = run(clean, "plain");
    assert_eq!(code, 0, "{err}");
    let (code, err, lines) = run(
        Faults {
            ready_before: Some(3),
            ..clean
        },
        "ready",
    );
    assert_eq!(code, 0, "{err}");
    assert!(err.contains("0 replies failed their frame check"), "{err}");
    assert_eq!(lines.len(), 7, "{lines:?}");
    // The same slots, decision for decision (the header names the policy's port: skip it).
    assert_eq!(lines[1..], plain[1..]);
}
