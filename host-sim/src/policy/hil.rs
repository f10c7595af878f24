//! Hardware in the loop: `hil:qemu:[MACHINE:]FIRMWARE.elf[@MODEL.q8]` starts QEMU with the HIL
//! firmware (`firmware/`, feature `hil`), its first serial port on QEMU's stdin/stdout, and
//! waits for the firmware's `Reply::Ready`. MACHINE ([`Machine`]) is `mps2-an386` (the
//! default: the Arm MPS2 board, Cortex-M4F, UART0) or `netduinoplus2` (an STM32F405, the
//! firmware built with `board-f405`, USART1); `hil:serial:PORT[@BAUD][@MODEL.q8]` talks to a board (or anything that
//! speaks the protocol, e.g. QEMU with `-serial pty`) over a serial port. Either way the
//! simulator flies whatever the firmware answers, lock-step: each slot, each flying UAV's
//! view goes out as a `Request::Decide` and the simulator waits for the reply (protocol
//! `onboard::hil`).
//!
//! Before the first slot a hello exchange checks the protocol version and the model the
//! firmware was flashed with against the scenario (U, K, |𝓛^int|) and, with `@MODEL.q8`,
//! against that file's CRC-32: a mismatch is refused naming both sides. A reply that fails its
//! frame check is asked for again (at most [`RETRIES`] times), then refused; no reply within
//! [`TIMEOUT`] ends the run. Either way the run stops with one line naming the UAV and slot
//! ([`Policy::take_failure`]); nothing that did not pass its CRC is ever flown.

use super::{Decision, Policy, PolicyError, SlotContext};
use crate::rng::Rng;
use crate::scenario::Scenario;
use onboard::hil::{
    decode, encode, ErrorCode, FrameError, Reply, Request, MAX_FRAME, PROTOCOL_VERSION,
};
use std::cell::RefCell;
use std::io::{Read, Write};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{channel, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

/// How long the simulator waits for one reply.
pub const TIMEOUT: Duration = Duration::from_secs(10);
/// How often a reply that failed its frame check is asked for again.
pub const RETRIES: u32 = 3;

/// Why the HIL link cannot be opened, or failed.
#[derive(Debug)]
pub enum HilError {
    /// The firmware file given does not exist.
    NoFirmware(String),
    /// `qemu-system-arm` could not be started.
    Qemu(std::io::Error),
    /// QEMU started without the pipe named.
    QemuPipe(&'static str),
    /// The serial port cannot be opened.
    Serial {
        /// The port.
        port: String,
        /// Why.
        source: serialport::Error,
    },
    /// The model file given with `@MODEL.q8` cannot be read.
    ModelFile {
        /// The path.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// A request does not fit a frame.
    RequestTooLarge(FrameError),
    /// The firmware's side of the link closed while reading (QEMU exited, the port went away).
    ReadClosed,
    /// The link closed while writing, or the reader stopped.
    WriteClosed,
    /// The firmware sent more than a frame without a delimiter.
    FrameOverflow,
    /// No reply within the link's timeout (10 s).
    Timeout,
    /// The firmware QEMU started did not announce itself (`Reply::Ready`) within the timeout.
    NoReady,
    /// Every try's reply failed its frame check.
    BadFrames,
    /// The hello exchange failed.
    Hello(Box<HilError>),
    /// The firmware speaks another protocol version.
    Protocol {
        /// The firmware's.
        firmware: u16,
    },
    /// The firmware refused the hello.
    HelloRefused(ErrorCode),
    /// The firmware answered the hello with another reply.
    UnexpectedHello(Box<Reply>),
    /// The firmware was flashed with another model than the file given.
    WrongModel {
        /// The CRC-32 the firmware reports.
        firmware: u32,
        /// The file's.
        file: u32,
    },
    /// The firmware's model has other dimensions than the scenario.
    WrongShape {
        /// The firmware's U, K (K_max for a GT-set network), |𝓛^int| and hidden width.
        dims: [u16; 4],
        /// Its observation layout.
        layout: u8,
        /// Its network: 0 the MLP, 1 the GT-set network (any K up to K_max).
        net_kind: u8,
        /// The scenario's U, K, |𝓛^int|.
        want: [u16; 3],
    },
    /// The firmware refused a view.
    ViewRefused(ErrorCode),
    /// The firmware answered a view with another reply.
    UnexpectedReply(Box<Reply>),
    /// A decision failed: the UAV, the slot, and why.
    AtSlot {
        /// The UAV.
        uav: usize,
        /// The slot.
        slot: usize,
        /// Why.
        source: Box<HilError>,
    },
}

impl std::fmt::Display for HilError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HilError::NoFirmware(p) => write!(f, "firmware {p}: no such file"),
            HilError::Qemu(e) => write!(
                f,
                "cannot start qemu-system-arm ({e}); install it (Debian: qemu-system-arm)"
            ),
            HilError::QemuPipe(which) => write!(f, "qemu: no {which}"),
            HilError::Serial { port, source } => write!(f, "serial port {port}: {source}"),
            HilError::ModelFile { path, source } => write!(f, "model file {path}: {source}"),
            HilError::RequestTooLarge(e) => write!(f, "request too large: {e:?}"),
            HilError::ReadClosed => f.write_str(
                "the firmware's serial link closed (QEMU exited, or the port went away)",
            ),
            HilError::WriteClosed => {
                f.write_str("the firmware's serial link closed (QEMU exited)")
            }
            HilError::FrameOverflow => f.write_str("a reply longer than a frame"),
            HilError::Timeout => write!(f, "no reply within {} s", TIMEOUT.as_secs()),
            HilError::NoReady => write!(
                f,
                "the firmware did not announce itself within {} s (a firmware of protocol {PROTOCOL_VERSION} sends a ready frame at boot: rebuild it, or check the QEMU machine)",
                TIMEOUT.as_secs()
            ),
            HilError::BadFrames => write!(
                f,
                "{} replies in a row failed their frame check",
                RETRIES + 1
            ),
            HilError::Hello(e) => write!(f, "hil: at hello: {e}"),
            HilError::Protocol { firmware } => write!(
                f,
                "hil: the firmware speaks protocol version {firmware}, this host {PROTOCOL_VERSION}"
            ),
            HilError::HelloRefused(code) => {
                write!(f, "hil: the firmware refused the hello: {code:?}")
            }
            HilError::UnexpectedHello(r) => write!(f, "hil: unexpected reply to hello: {r:?}"),
            HilError::WrongModel { firmware, file } => write!(
                f,
                "hil: the firmware was flashed with the model of CRC {firmware:08x}, the model file has {file:08x}"
            ),
            HilError::WrongShape {
                dims,
                layout,
                net_kind,
                want,
            } => write!(
                f,
                "hil: the firmware's model has U={}, {}={}, {} intervals (hidden {}, observation layout {layout}); the scenario has U={}, K={}, {} intervals",
                dims[0],
                if *net_kind == 1 { "K_max" } else { "K" },
                dims[1],
                dims[2],
                dims[3],
                want[0],
                want[1],
                want[2]
            ),
            HilError::ViewRefused(code) => write!(f, "the firmware refused the view: {code:?}"),
            HilError::UnexpectedReply(r) => write!(f, "unexpected reply {r:?}"),
            HilError::AtSlot { uav, slot, source } => {
                write!(f, "hil: UAV {uav} at slot {slot}: {source}")
            }
        }
    }
}

impl std::error::Error for HilError {}

/// Frames the firmware sent, or how the link ended.
enum Incoming {
    Frame(Vec<u8>),
    /// The firmware's side closed (QEMU exited) or overflowed a frame.
    Closed(HilError),
}

struct Link {
    /// QEMU, when the policy started it.
    child: Option<Child>,
    to_fw: Box<dyn Write + Send>,
    from_fw: Receiver<Incoming>,
    /// The model the firmware reported at hello.
    model: Option<(u32, [u16; 4], u8, u8)>,
    /// Replies that failed their frame check and were asked for again.
    bad_replies: u32,
    /// Wall time spent waiting for decisions, and how many.
    waited: Duration,
    decisions: u64,
    /// The cycles each decision took, where the firmware counts them.
    cycles: Vec<u32>,
    /// The encoder's buffers, allocated once: the payload before COBS, and the frame.
    scratch: Vec<u8>,
    frame: Vec<u8>,
}

/// The HIL policy.
pub struct HilPolicy {
    name: String,
    expect_crc: Option<u32>,
    link: RefCell<Link>,
    failure: Option<HilError>,
}

/// The boards `hil:qemu` emulates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Machine {
    /// Arm's MPS2-AN386 (Cortex-M4F), UART0: the firmware's default build.
    Mps2An386,
    /// The Netduino Plus 2, an STM32F405 (Cortex-M4F), USART1: the `board-f405` build.
    NetduinoPlus2,
}

impl Machine {
    /// Every machine, by its QEMU name.
    pub const ALL: [Machine; 2] = [Machine::Mps2An386, Machine::NetduinoPlus2];

    /// QEMU's name of the machine (`-M`).
    pub fn qemu_name(self) -> &'static str {
        match self {
            Machine::Mps2An386 => "mps2-an386",
            Machine::NetduinoPlus2 => "netduinoplus2",
        }
    }

    /// `-M` and, where the machine has a choice, `-cpu`.
    fn args(self) -> &'static [&'static str] {
        match self {
            Machine::Mps2An386 => &["-M", "mps2-an386", "-cpu", "cortex-m4"],
            Machine::NetduinoPlus2 => &["-M", "netduinoplus2"],
        }
    }

    /// Splits `MACHINE:REST` off a `hil:qemu:` argument; without a known machine name first,
    /// the default machine and the whole argument.
    pub fn split(arg: &str) -> (Machine, &str) {
        for m in Machine::ALL {
            if let Some(rest) = arg
                .strip_prefix(m.qemu_name())
                .and_then(|r| r.strip_prefix(':'))
            {
                return (m, rest);
            }
        }
        (Machine::Mps2An386, arg)
    }
}

impl HilPolicy {
    /// Starts `qemu-system-arm` emulating `machine` with `firmware` and waits for its ready
    /// frame; `expect_model`, when given, is the blob the firmware must have been flashed with.
    pub fn qemu(
        name: String,
        machine: Machine,
        firmware: &str,
        expect_model: Option<&str>,
    ) -> Result<Self, HilError> {
        if !std::path::Path::new(firmware).is_file() {
            return Err(HilError::NoFirmware(firmware.to_string()));
        }
        let expect_crc = expected_crc(expect_model)?;
        let mut child = Command::new("qemu-system-arm")
            .args(machine.args())
            .args(["-display", "none"])
            .args(["-monitor", "none", "-serial", "stdio", "-kernel", firmware])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .map_err(HilError::Qemu)?;
        let to_fw: ChildStdin = child.stdin.take().ok_or(HilError::QemuPipe("stdin"))?;
        let from_fw = child.stdout.take().ok_or(HilError::QemuPipe("stdout"))?;
        let policy = Self::over(
            name,
            Box::new(to_fw),
            Box::new(from_fw),
            Some(child),
            expect_crc,
        )?;
        // A USART that is not yet enabled drops what arrives: nothing is sent before the
        // firmware says its receiver is on.
        policy.link.borrow_mut().wait_ready()?;
        Ok(policy)
    }

    /// Opens serial port `port` at `baud` (8N1, no flow control).
    pub fn serial(
        name: String,
        port: &str,
        baud: u32,
        expect_model: Option<&str>,
    ) -> Result<Self, HilError> {
        let expect_crc = expected_crc(expect_model)?;
        let serial = |source| HilError::Serial {
            port: port.to_string(),
            source,
        };
        let p = serialport::new(port, baud)
            .timeout(Duration::from_millis(200))
            .open()
            .map_err(serial)?;
        let reader = p.try_clone().map_err(serial)?;
        Self::over(
            name,
            Box::new(p),
            Box::new(PortReader(reader)),
            None,
            expect_crc,
        )
    }

    fn over(
        name: String,
        to_fw: Box<dyn Write + Send>,
        mut from_fw: Box<dyn Read + Send>,
        child: Option<Child>,
        expect_crc: Option<u32>,
    ) -> Result<Self, HilError> {
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let mut frame = Vec::new();
            let mut buf = [0u8; 4096];
            loop {
                match from_fw.read(&mut buf) {
                    Ok(0) | Err(_) => {
                        let _ = tx.send(Incoming::Closed(HilError::ReadClosed));
                        return;
                    }
                    Ok(n) => {
                        for &b in &buf[..n] {
                            if b == 0 {
                                if tx
                                    .send(Incoming::Frame(std::mem::take(&mut frame)))
                                    .is_err()
                                {
                                    return;
                                }
                            } else if frame.len() < MAX_FRAME {
                                frame.push(b);
                            } else {
                                let _ = tx.send(Incoming::Closed(HilError::FrameOverflow));
                                return;
                            }
                        }
                    }
                }
            }
        });
        Ok(HilPolicy {
            name,
            expect_crc,
            link: RefCell::new(Link {
                child,
                to_fw,
                from_fw: rx,
                model: None,
                bad_replies: 0,
                waited: Duration::ZERO,
                decisions: 0,
                cycles: Vec::new(),
                scratch: vec![0u8; MAX_FRAME],
                frame: vec![0u8; MAX_FRAME],
            }),
            failure: None,
        })
    }

    /// Replies that failed their frame check (and were asked for again), decisions made, and
    /// the mean wall time per decision round trip.
    pub fn link_stats(&self) -> (u32, u64, Duration) {
        let l = self.link.borrow();
        let per = if l.decisions > 0 {
            l.waited / l.decisions as u32
        } else {
            Duration::ZERO
        };
        (l.bad_replies, l.decisions, per)
    }
}

impl Link {
    fn send(&mut self, req: &Request) -> Result<(), HilError> {
        let n =
            encode(req, &mut self.scratch, &mut self.frame).map_err(HilError::RequestTooLarge)?;
        self.to_fw
            .write_all(&self.frame[..n])
            .and_then(|()| self.to_fw.flush())
            .map_err(|_| HilError::WriteClosed)
    }

    /// Waits for the firmware's boot announcement (`Reply::Ready`); frames before it that are
    /// not one (line noise at power-up) are skipped.
    fn wait_ready(&mut self) -> Result<(), HilError> {
        let deadline = Instant::now() + TIMEOUT;
        loop {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.from_fw.recv_timeout(left) {
                Ok(Incoming::Frame(mut f)) => match decode::<Reply>(&mut f) {
                    Ok(Reply::Ready { version }) if version == PROTOCOL_VERSION => return Ok(()),
                    Ok(Reply::Ready { version }) => {
                        return Err(HilError::Protocol { firmware: version })
                    }
                    _ => {}
                },
                Ok(Incoming::Closed(why)) => return Err(why),
                Err(RecvTimeoutError::Timeout) => return Err(HilError::NoReady),
                Err(RecvTimeoutError::Disconnected) => return Err(HilError::WriteClosed),
            }
        }
    }

    /// One request, one reply: a reply that fails its frame check is asked for again; a ready
    /// frame (a board that started, or restarted, on the line) is no reply and is skipped.
    fn exchange(&mut self, req: &Request) -> Result<Reply, HilError> {
        for _ in 0..=RETRIES {
            self.send(req)?;
            let start = Instant::now();
            let got = loop {
                match self.from_fw.recv_timeout(TIMEOUT) {
                    Ok(Incoming::Frame(mut f)) => match decode::<Reply>(&mut f) {
                        Ok(Reply::Ready { .. }) => continue,
                        decoded => break Ok(decoded),
                    },
                    Ok(Incoming::Closed(why)) => break Err(why),
                    Err(RecvTimeoutError::Timeout) => break Err(HilError::Timeout),
                    Err(RecvTimeoutError::Disconnected) => break Err(HilError::WriteClosed),
                }
            };
            self.waited += start.elapsed();
            match got? {
                Ok(r) => return Ok(r),
                Err(_) => self.bad_replies += 1,
            }
        }
        Err(HilError::BadFrames)
    }
}

/// The model CRC the firmware must report, from the model file given.
fn expected_crc(model: Option<&str>) -> Result<Option<u32>, HilError> {
    model
        .map(|m| {
            let bytes = std::fs::read(m).map_err(|source| HilError::ModelFile {
                path: m.to_string(),
                source,
            })?;
            Ok(onboard::hil::model_crc(&bytes))
        })
        .transpose()
}

/// A serial port read side that waits: its read timeout (so that a clone can be dropped) is
/// not the end of the link.
struct PortReader(Box<dyn serialport::SerialPort>);

impl Read for PortReader {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        loop {
            match self.0.read(buf) {
                Err(e) if e.kind() == std::io::ErrorKind::TimedOut => continue,
                r => return r,
            }
        }
    }
}

impl Drop for HilPolicy {
    fn drop(&mut self) {
        if let Some(c) = self.link.get_mut().child.as_mut() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

impl Policy for HilPolicy {
    fn name(&self) -> &str {
        &self.name
    }

    fn learned(&self) -> bool {
        true
    }

    fn check_scenario(&self, scenario: &Scenario) -> Result<(), PolicyError> {
        let mut l = self.link.borrow_mut();
        let want = [
            scenario.num_uavs as u16,
            scenario.num_gts as u16,
            scenario.intervals.len() as u16,
        ];
        let (crc, dims, layout, net_kind) = match l.model {
            Some(m) => m,
            None => {
                let hello = Request::Hello {
                    version: PROTOCOL_VERSION,
                    params: scenario.onboard_params(),
                };
                match l
                    .exchange(&hello)
                    .map_err(|e| HilError::Hello(Box::new(e)))?
                {
                    Reply::Hello { version, .. } if version != PROTOCOL_VERSION => {
                        return Err(HilError::Protocol { firmware: version }.into())
                    }
                    Reply::Hello {
                        model_crc,
                        n_uav,
                        n_gt,
                        n_int,
                        hidden,
                        obs_layout,
                        net_kind,
                        ..
                    } => {
                        let m = (
                            model_crc,
                            [n_uav, n_gt, n_int, hidden],
                            obs_layout,
                            net_kind,
                        );
                        l.model = Some(m);
                        m
                    }
                    Reply::Error { code } => return Err(HilError::HelloRefused(code).into()),
                    other => return Err(HilError::UnexpectedHello(Box::new(other)).into()),
                }
            }
        };
        if let Some(file) = self.expect_crc.filter(|&e| e != crc) {
            return Err(HilError::WrongModel {
                firmware: crc,
                file,
            }
            .into());
        }
        // A GT-set network (kind 1) serves any K up to its K_max; an MLP exactly its K.
        let fits = dims[0] == want[0]
            && dims[2] == want[2]
            && if net_kind == 1 {
                (1..=dims[1]).contains(&want[1])
            } else {
                dims[1] == want[1]
            };
        if !fits {
            return Err(HilError::WrongShape {
                dims,
                layout,
                net_kind,
                want,
            }
            .into());
        }
        Ok(())
    }

    fn act(&mut self, ctx: &SlotContext<'_>, _rng: &mut Rng, out: &mut [Decision]) {
        if self.failure.is_some() {
            return;
        }
        let l = self.link.get_mut();
        for (u, d) in out.iter_mut().enumerate() {
            if !ctx.active.get(u).copied().unwrap_or(false) {
                continue;
            }
            let Some(view) = ctx.views.get(u) else {
                continue;
            };
            let req = Request::Decide {
                slot: ctx.t as u32,
                view: view.clone(),
            };
            let fail = |e: HilError| HilError::AtSlot {
                uav: u,
                slot: ctx.t,
                source: Box::new(e),
            };
            match l.exchange(&req) {
                Ok(Reply::Decision {
                    slot,
                    uav,
                    decision,
                    cycles,
                }) if slot as usize == ctx.t && usize::from(uav) == u => {
                    l.decisions += 1;
                    if let Some(c) = cycles {
                        l.cycles.push(c);
                    }
                    *d = decision;
                }
                Ok(Reply::Error { code }) => {
                    self.failure = Some(fail(HilError::ViewRefused(code)));
                    return;
                }
                Ok(other) => {
                    self.failure = Some(fail(HilError::UnexpectedReply(Box::new(other))));
                    return;
                }
                Err(e) => {
                    self.failure = Some(fail(e));
                    return;
                }
            }
        }
    }

    fn take_failure(&mut self) -> Option<PolicyError> {
        self.failure.take().map(PolicyError::Hil)
    }

    fn link_report(&self) -> Option<String> {
        let (bad, n, per) = self.link_stats();
        let l = self.link.borrow();
        let mut c = l.cycles.clone();
        c.sort_unstable();
        let cycles = match (c.get(c.len() / 2), c.last()) {
            (Some(median), Some(max)) => {
                format!("{median} cycles per decision (median; max {max})")
            }
            _ => "the target counts no cycles".to_string(),
        };
        Some(format!(
            "hil: {n} decisions by the firmware, {:.1} ms each (round trip), {cycles}; {bad} replies failed their frame check and were asked for again",
            per.as_secs_f64() * 1e3
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_machine_name_before_the_firmware_selects_the_machine() {
        assert_eq!(
            Machine::split("netduinoplus2:fw.elf@m.q8"),
            (Machine::NetduinoPlus2, "fw.elf@m.q8")
        );
        assert_eq!(
            Machine::split("mps2-an386:fw.elf"),
            (Machine::Mps2An386, "fw.elf")
        );
        // No machine name: the default, and the whole argument is the firmware (a path with a
        // colon included).
        assert_eq!(Machine::split("fw.elf"), (Machine::Mps2An386, "fw.elf"));
        assert_eq!(
            Machine::split("netduinoplus2.elf"),
            (Machine::Mps2An386, "netduinoplus2.elf")
        );
        assert_eq!(Machine::split("c:fw.elf"), (Machine::Mps2An386, "c:fw.elf"));
        assert_eq!(Machine::NetduinoPlus2.args(), ["-M", "netduinoplus2"]);
    }
}
