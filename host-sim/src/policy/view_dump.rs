//! `host-sim run --dump-views FILE`: every view the policy is asked to decide on, as the HIL
//! link would send it (`onboard::hil` frames of `Request::Decide { slot, view }`, one per
//! flying UAV and slot, in order), written beside the run. A consumer that decides from the
//! same views (the MAVLink companion bridge, `companion/`) reads them back with
//! `onboard::hil::decode`; with the same model and monitor it decides as the run's policy did
//! (its monitor sees the GT asked for where the run's saw the GT served: they differ only when
//! the swarm's conflict rule gives a GT to another UAV).

use super::{Decision, DecisionDetails, Policy, PolicyError, SlotContext};
use crate::rng::Rng;
use crate::scenario::Scenario;
use onboard::hil::{encode, Request, MAX_FRAME};
use std::io::Write;

/// `inner`, with each slot's views written to `out` first.
pub struct ViewDump {
    inner: Box<dyn Policy>,
    out: Box<dyn Write>,
    scratch: Vec<u8>,
    frame: Vec<u8>,
    /// The first write error, which stops the run (`take_failure`).
    failure: Option<std::io::Error>,
}

impl ViewDump {
    /// Wraps `inner`; frames go to `out`.
    pub fn new(inner: Box<dyn Policy>, out: Box<dyn Write>) -> Self {
        ViewDump {
            inner,
            out,
            scratch: vec![0; MAX_FRAME],
            frame: vec![0; MAX_FRAME],
            failure: None,
        }
    }
}

impl Policy for ViewDump {
    fn name(&self) -> &str {
        self.inner.name()
    }

    fn act(&mut self, ctx: &SlotContext<'_>, rng: &mut Rng, out: &mut [Decision]) {
        for (view, _) in ctx.views.iter().zip(ctx.active).filter(|(_, &a)| a) {
            if self.failure.is_some() {
                break;
            }
            let req = Request::Decide {
                slot: ctx.t as u32,
                view: view.clone(),
            };
            let written = encode(&req, &mut self.scratch, &mut self.frame)
                .map_err(|e| std::io::Error::other(format!("{e:?}")))
                .and_then(|n| self.out.write_all(&self.frame[..n]));
            if let Err(e) = written {
                self.failure = Some(e);
            }
        }
        // Every slot's frames reach the file before the slot is flown.
        if let Err(e) = self.out.flush() {
            self.failure.get_or_insert(e);
        }
        self.inner.act(ctx, rng, out);
    }

    fn served(&mut self, ctx: &SlotContext<'_>, served: &[Decision]) {
        self.inner.served(ctx, served);
    }

    fn begin_episode(&mut self) {
        self.inner.begin_episode();
    }

    fn record_details(&mut self, on: bool) {
        self.inner.record_details(on);
    }

    fn details(&self, u: usize) -> Option<&DecisionDetails> {
        self.inner.details(u)
    }

    fn rule_prior_decided(&self, u: usize) -> Option<bool> {
        self.inner.rule_prior_decided(u)
    }

    fn monitor_stalls(&self) -> Option<u32> {
        self.inner.monitor_stalls()
    }

    fn link_report(&self) -> Option<String> {
        self.inner.link_report()
    }

    fn take_failure(&mut self) -> Option<PolicyError> {
        match self.failure.take() {
            Some(e) => Some(PolicyError::DumpViews(e)),
            None => self.inner.take_failure(),
        }
    }

    fn learned(&self) -> bool {
        self.inner.learned()
    }

    fn check_scenario(&self, scenario: &Scenario) -> Result<(), PolicyError> {
        self.inner.check_scenario(scenario)
    }
}
