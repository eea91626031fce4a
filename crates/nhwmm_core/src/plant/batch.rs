//! Several closed chains of the same size stepped as one: a batch of runs side by side in the
//! SIMD lanes. At N = 2 one run fills half a chunk of four lanes; two runs fill it.
//!
//! The state holds every collective's payload entries first (6 each), then all their agents
//! (11 each), collective by collective, so that the chunk kernels of
//! [`super::collective`] run over all the agents at once and a chunk may hold agents of two
//! collectives. Every lane computes its own agent and each payload system sums its own agents in
//! their order, so each collective's results are bitwise what its [`ClosedChain`] gives alone
//! on the same kernel build. RK4 is elementwise, so the same holds for the step.
//!
//! A collective's failure (a non-finite state, a singular system) ends only its own evaluation
//! ([`Batch::take_failure`]); the others go on. The runs keep their own [`ClosedChain`]s, into
//! which the batch writes their state, evaluation and wrist samples after each part of a period
//! ([`Batch::write_evaluation`], [`Batch::write_state`], [`Batch::write_sensed`]): what the
//! loop's sensing, checks and record read of each run is the same as alone.

use super::closed_chain::ClosedChain;
use super::collective::{evaluate_collectives, Collective, Half, Workspace};
use super::layout::{AGENT_STATE, PAYLOAD_STATE};
use super::{PlantView, Rk4};
use crate::error::{Error, Result};
use crate::lanes::Kernel;
use crate::math::Nu;

/// Same-size collectives stepped together, with their state and every buffer, allocated once.
#[derive(Debug, Clone)]
pub struct Batch {
    collectives: Vec<Collective>,
    /// Agents per collective.
    n: usize,
    x: Vec<f64>,
    ws: Workspace,
    rk: Rk4,
    /// `ws` holds the torque-free half at the current state `x`.
    prepared: bool,
}

impl Batch {
    /// The batch of `members`' collectives at their current states, on the kernel build
    /// `kernel`. They must all have the same number of agents.
    pub fn new<'a>(
        members: impl IntoIterator<Item = &'a ClosedChain>,
        kernel: Kernel,
    ) -> Result<Self> {
        let members: Vec<&ClosedChain> = members.into_iter().collect();
        let n = members.first().map_or(0, |m| m.collective.len());
        if let Some(m) = members.iter().find(|m| m.collective.len() != n) {
            return Err(Error::SizeMismatch {
                quantity: "agents of a batch's collective".into(),
                expected: format!("{n} (the first collective's)"),
                got: format!("{}", m.collective.len()),
            });
        }
        let k = members.len();
        let mut x = vec![0.0; PAYLOAD_STATE * k + AGENT_STATE * n * k];
        let (payloads, agents) = x.split_at_mut(PAYLOAD_STATE * k);
        for (r, m) in members.iter().enumerate() {
            let (p, a) = m.state().split_at(PAYLOAD_STATE);
            payloads[PAYLOAD_STATE * r..PAYLOAD_STATE * (r + 1)].copy_from_slice(p);
            agents[AGENT_STATE * n * r..AGENT_STATE * n * (r + 1)].copy_from_slice(a);
        }
        let collectives: Vec<Collective> = members.iter().map(|m| m.collective.clone()).collect();
        Ok(Batch {
            ws: Workspace::for_collectives(&collectives, kernel),
            rk: Rk4::new(x.len()),
            collectives,
            n,
            x,
            prepared: false,
        })
    }

    /// Number of collectives.
    pub fn len(&self) -> usize {
        self.collectives.len()
    }

    /// No collectives?
    pub fn is_empty(&self) -> bool {
        self.collectives.is_empty()
    }

    /// Agents per collective.
    pub fn agents(&self) -> usize {
        self.n
    }

    /// [`Plant::begin`](super::Plant::begin) for every collective; `tau` holds every agent's
    /// torques, collective by collective.
    pub fn begin(&mut self, t: f64, dt: f64, tau: &[Nu]) {
        let (cs, ws, prepared) = (&self.collectives, &mut self.ws, self.prepared);
        // the derivative never fails as a whole: each collective's failure is kept apart
        let _ = self.rk.begin(&self.x, t, dt, |_, x, xd| {
            let half = if prepared {
                Half::Finish {
                    tau,
                    xdot: Some(xd),
                }
            } else {
                Half::Both {
                    tau,
                    xdot: Some(xd),
                    records: true,
                }
            };
            evaluate_collectives(cs, x, ws, half);
            Ok(())
        });
        self.prepared = true;
    }

    /// [`Plant::advance`](super::Plant::advance) for every collective. A collective that fails
    /// in a stage gets a state that means nothing: its run ends there.
    pub fn advance(&mut self, t: f64, dt: f64, tau: &[Nu]) {
        self.prepared = false;
        let (cs, ws) = (&self.collectives, &mut self.ws);
        let _ = self.rk.finish(&mut self.x, t, dt, |_, x, xd| {
            let half = Half::Both {
                tau,
                xdot: Some(xd),
                records: false,
            };
            evaluate_collectives(cs, x, ws, half);
            Ok(())
        });
    }

    /// [`Plant::sample_sensors`](super::Plant::sample_sensors) for every collective.
    pub fn sample_sensors(&mut self, tau: &[Nu]) {
        let half = Half::Both {
            tau,
            xdot: None,
            records: true,
        };
        evaluate_collectives(&self.collectives, &self.x, &mut self.ws, half);
        self.prepared = true;
    }

    /// Collective `r`'s first failure since the last take, if it had one: the error its
    /// [`ClosedChain`] would have returned alone.
    pub fn take_failure(&mut self, r: usize) -> Option<Error> {
        self.ws.take_failure(r)
    }

    /// Collective `r`'s agents, as a range of the batch's.
    fn agents_of(&self, r: usize) -> std::ops::Range<usize> {
        self.n * r..self.n * (r + 1)
    }

    /// The last evaluation's records and grasp forces of collective `r` into `member`.
    pub fn write_evaluation(&self, r: usize, member: &mut ClosedChain) {
        let (_, ws, _) = member.seat_mut();
        let range = self.agents_of(r);
        ws.agents.copy_from_slice(&self.ws.agents[range.clone()]);
        ws.grasp_forces
            .copy_from_slice(&self.ws.grasp_forces[range]);
    }

    /// Collective `r`'s state into `member`.
    pub fn write_state(&self, r: usize, member: &mut ClosedChain) {
        let (x, _, _) = member.seat_mut();
        let (p, a) = x.split_at_mut(PAYLOAD_STATE);
        let k = self.len();
        p.copy_from_slice(&self.x[PAYLOAD_STATE * r..PAYLOAD_STATE * (r + 1)]);
        let agents = PAYLOAD_STATE * k + AGENT_STATE * self.n * r;
        a.copy_from_slice(&self.x[agents..agents + AGENT_STATE * self.n]);
    }

    /// Collective `r`'s wrist samples (the grasp forces of the last
    /// [`sample_sensors`](Self::sample_sensors)) into `member`.
    pub fn write_sensed(&self, r: usize, member: &mut ClosedChain) {
        let (_, _, sensed) = member.seat_mut();
        sensed.copy_from_slice(&self.ws.grasp_forces[self.agents_of(r)]);
    }
}
