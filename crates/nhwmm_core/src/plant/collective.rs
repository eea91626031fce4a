//! The closed-chain plant: N agents and one payload, each end-effector pinned to its grasp point.
//!
//! State (flat, length `6 + 11 N`, [`super::layout`]): payload pose `[x_o, y_o, psi]` and twist,
//! then per agent `q` (7) and `nu` (4). The equations, for agent i with grasp force `F_i` (the force its
//! end-effector applies to the payload, world frame):
//!
//! ```text
//! M~_i nudot_i + h~_i = tau_i - J_i^T F_i                    (eq. 13, reduced)
//! M_o xdd_o           = sum_i W_i F_i                         (eq. 2-3, planar)
//! J_i nudot_i + Jdot_i nu_i = W_i^T xdd_o - psidot^2 r_i - 2 alpha phidot_i - beta^2 phi_i
//! ```
//! The last line is the loop closure `ee_i = x_o + R(psi) rho_i` differentiated twice, with
//! Baumgarte stabilization of the residual `phi_i`. Eliminating each agent's accelerations,
//! `F_i = Lambda_i (b_i - W_i^T xdd_o)`, leaves one 3 x 3 system for the payload,
//! `(M_o + sum W_i Lambda_i W_i^T) xdd_o = sum W_i Lambda_i b_i`: the solve is O(N), exact, and
//! yields the grasp forces (what the wrist force sensors read).

use crate::error::{Error, Result};
use crate::lanes::isa::{Avx2, Baseline, Isa, LaneKernel};
use crate::lanes::{F64x4, Kernel, Real};
use crate::math::{
    inverse2_lanes, mul4, mul_abt, perp, rotate, wrap_angle, Ldl, M3x2, M4x2, Mat3, Nu, Rot2, Vec2,
    Vec3, M2, M3, Q, V2, V3, V4, V7,
};
use crate::model::dynamics::terms_and_kinematics;
use crate::model::{link2_heading, link2_yaw_rate, WmmParams};
use crate::parallel::{for_each_part, Groups, Workers};
use crate::payload::{grasp_map, PayloadInertia};
use crate::signals::{AgentSensors, Sensors};
use std::sync::Arc;

use super::layout::{StateLayout, AGENT_STATE, PAYLOAD_STATE};

/// Baumgarte stabilization of the loop closure: `phidd + 2 alpha phid + beta^2 phi = 0`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Baumgarte {
    /// alpha, 1/s. Default 10.
    pub alpha: f64,
    /// beta, 1/s. Default 10 (critically damped with alpha = beta).
    pub beta: f64,
}

impl Default for Baumgarte {
    fn default() -> Self {
        Baumgarte {
            alpha: 10.0,
            beta: 10.0,
        }
    }
}

/// The physical collective: agents, payload, grasp points, closure stabilization.
#[derive(Debug, Clone)]
pub struct Collective {
    pub agents: Vec<WmmParams>,
    pub payload: PayloadInertia,
    /// rho_i, payload frame, m.
    pub grasps: Vec<Vec2>,
    pub baumgarte: Baumgarte,
}

/// The torque-free half of one chunk's evaluation ([`Collective::prepare`]): a chunk is one
/// agent (`T = f64`) or `T::LANES` agents side by side. Kept for the torque half
/// ([`Collective::finish`]), which a plant may run more than once per preparation. Only what the
/// torque half reads: what recording reads goes straight to the agents' records, and what the
/// serial sums read to the chunk's [`SystemPart`], so that each pass streams through compact
/// storage (at N = 10,000 the per-chunk storage does not fit the caches).
#[derive(Debug, Clone, Copy, Default)]
struct Prepared<T: Real> {
    /// `M~ = L D L^T`.
    chol: Ldl<4, T>,
    /// `h~`.
    bias: V4<T>,
    /// `L^-1 J^T`, by columns.
    y0: V4<T>,
    y1: V4<T>,
    /// `Lambda = (J M~^-1 J^T)^-1`.
    lambda: M2<T>,
    /// `r = R(psi) rho`, world frame.
    r: V2<T>,
    /// `W Lambda`.
    wl: M3x2<T>,
    /// The torque-free terms of `b`, kept apart so that `b` sums them in one fixed order:
    /// `Jdot nu`, `psidot^2 r`, `2 alpha phid`, `beta^2 phi`.
    b_terms: [V2<T>; 4],
    /// `qdot = S nu`.
    qdot: V7<T>,
}

/// What the serial passes over the chunks read of one chunk: its parts of the payload system
/// and of its right-hand side, and its failures.
#[derive(Debug, Clone, Copy, Default)]
struct SystemPart<T: Real> {
    /// `W Lambda W^T`.
    k_part: M3<T>,
    /// `W Lambda b` (of the last torque half).
    rhs_part: V3<T>,
    /// Lanes whose M~ is not positive definite, and whose `J M~^-1 J^T` is singular.
    bad_chol: u32,
    bad_lambda: u32,
}

/// The torque half of one chunk's evaluation, as the grasp forces need it.
#[derive(Debug, Clone, Copy, Default)]
struct Finished<T: Real> {
    /// `L^-1 (tau - h~)`.
    y_free: V4<T>,
    /// `b = J M~^-1 (tau - h~) + Jdot nu + ...`.
    b: V2<T>,
    /// The grasp forces `F = Lambda (b - W^T xdd_o)` and `nudot` (the latter only when the
    /// state derivative is asked for).
    force: V2<T>,
    nudot: V4<T>,
}

/// Per-chunk storage of one kernel build.
#[derive(Debug, Clone, Default)]
struct Chunks<T: Real> {
    /// Agent parameters and grasp points side by side (empty for `T = f64`, which reads the
    /// collective's own).
    params: Vec<WmmParams<T>>,
    grasps: Vec<V2<T>>,
    prepared: Vec<Prepared<T>>,
    finished: Vec<Finished<T>>,
    parts: Vec<SystemPart<T>>,
    /// Per collective, its payload and its payload's acceleration in every lane: what a chunk
    /// whose lanes all hold that collective's agents reads (a chunk shared by two collectives
    /// gathers its lanes' own).
    pays: Vec<PayloadLanes<T>>,
    accs: Vec<V3<T>>,
}

impl<T: Real> Chunks<T> {
    /// Storage for `chunks` chunks; the lane builds gather the agents of `cs` (one collective,
    /// or a batch's) side by side, the scalar build reads them in place (`cs` empty).
    fn new(cs: &[Collective], systems: usize, chunks: usize) -> Self {
        let n = cs.first().map_or(0, Collective::len);
        let total = n * cs.len();
        let whole = n > 0 && cs.iter().all(|c| c.len() == n && c.grasps.len() == n);
        let (params, grasps) = if whole {
            let agent = |ch: usize, k: usize| locate(cs, n, lane_agent::<T>(total, ch, k));
            (
                (0..chunks)
                    .map(|ch| {
                        WmmParams::<T>::gather(|k| {
                            let (c, i) = agent(ch, k);
                            &c.agents[i]
                        })
                    })
                    .collect(),
                (0..chunks)
                    .map(|ch| {
                        let rho = |k: usize| {
                            let (c, i) = agent(ch, k);
                            c.grasps[i]
                        };
                        V2::new(T::from_fn(|k| rho(k).x), T::from_fn(|k| rho(k).y))
                    })
                    .collect(),
            )
        } else {
            (Vec::new(), Vec::new())
        };
        Chunks {
            params,
            grasps,
            prepared: vec![Prepared::default(); chunks],
            finished: vec![Finished::default(); chunks],
            parts: vec![SystemPart::default(); chunks],
            pays: vec![PayloadLanes::splat(&PayloadScalars::default()); systems],
            accs: vec![V3::zeros(); systems],
        }
    }
}

/// Agent `g` of the collectives `cs` of `n` agents each, one after another: its collective
/// and its index in it.
#[inline(always)]
fn locate(cs: &[Collective], n: usize, g: usize) -> (&Collective, usize) {
    match cs {
        [c] => (c, g),
        _ => (&cs[g / n], g % n),
    }
}

/// A kernel number type with its storage in the [`Workspace`].
trait KernelReal: Real {
    /// This build's storage.
    fn pick<'a>(scalar: &'a mut Chunks<f64>, lanes: &'a mut Chunks<F64x4>) -> &'a mut Chunks<Self>;
    /// The parameters of a chunk's agents (for one lane, the collective's own: agent `chunk` of
    /// the collectives `cs` of `n` agents each, one after another).
    fn params<'a>(
        cs: &'a [Collective],
        n: usize,
        gathered: &'a [WmmParams<Self>],
        chunk: usize,
    ) -> &'a WmmParams<Self>;
    /// The grasp points `rho` of a chunk's agents, payload frame.
    fn grasp(cs: &[Collective], n: usize, gathered: &[V2<Self>], chunk: usize) -> V2<Self>;
}

impl KernelReal for f64 {
    #[inline(always)]
    fn pick<'a>(scalar: &'a mut Chunks<f64>, _: &'a mut Chunks<F64x4>) -> &'a mut Chunks<f64> {
        scalar
    }
    #[inline(always)]
    fn params<'a>(
        cs: &'a [Collective],
        n: usize,
        _: &'a [WmmParams<f64>],
        chunk: usize,
    ) -> &'a WmmParams<f64> {
        let (c, i) = locate(cs, n, chunk);
        &c.agents[i]
    }
    #[inline(always)]
    fn grasp(cs: &[Collective], n: usize, _: &[V2<f64>], chunk: usize) -> V2<f64> {
        let (c, i) = locate(cs, n, chunk);
        c.grasps[i]
    }
}

impl KernelReal for F64x4 {
    #[inline(always)]
    fn pick<'a>(_: &'a mut Chunks<f64>, lanes: &'a mut Chunks<F64x4>) -> &'a mut Chunks<F64x4> {
        lanes
    }
    #[inline(always)]
    fn params<'a>(
        _: &'a [Collective],
        _: usize,
        p: &'a [WmmParams<F64x4>],
        chunk: usize,
    ) -> &'a WmmParams<F64x4> {
        &p[chunk]
    }
    #[inline(always)]
    fn grasp(_: &[Collective], _: usize, g: &[V2<F64x4>], chunk: usize) -> V2<F64x4> {
        g[chunk]
    }
}

/// Workspace of the forward dynamics, sized once for N agents and one kernel build.
#[derive(Debug, Clone)]
pub struct Workspace {
    kernel: Kernel,
    scalar: Chunks<f64>,
    lanes: Chunks<F64x4>,
    /// Per collective (one, or a batch's): its payload system and its failures.
    systems: Vec<PayloadSystem>,
    /// The threads the chunks are split over within each evaluation (`None`: the caller's).
    workers: Option<Arc<Workers>>,
    /// F_i of the last evaluation, world frame (what each end-effector applies to the payload).
    pub grasp_forces: Vec<Vec2>,
    /// Per agent, at the state of the last evaluation: what recording needs, so it is not
    /// computed twice.
    pub agents: Vec<AgentEvaluation>,
}

/// One collective's payload in an evaluation: what every lane of its agents reads of the
/// payload, its system `M_o + sum W Lambda W^T` and right-hand side, the acceleration solved
/// for, and the first failure (an agent's or the system's), which ends this collective's
/// evaluation but not the others' of a batch.
#[derive(Debug, Clone, Default)]
struct PayloadSystem {
    pay: PayloadScalars,
    k: Mat3,
    rhs: Vec3,
    /// `k` factorized (valid without a failure).
    ldl: Ldl<3>,
    acc: Vec3,
    failure: Option<Error>,
}

/// A payload's pose and twist as its agents' kernels read them, computed once per evaluation
/// in `f64` (see [`PayloadLanes`]).
#[derive(Debug, Clone, Copy, Default)]
struct PayloadScalars {
    p_o: Vec2,
    v_o: Vec2,
    psid: f64,
    cos: f64,
    sin: f64,
    psid2: f64,
    alpha2: f64,
    beta2: f64,
}

/// Quantities of one agent at the state of the last forward-dynamics evaluation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AgentEvaluation {
    /// End-effector position, world frame.
    pub ee: Vec2,
    /// Look-ahead point P_a, world frame.
    pub lookahead: Vec2,
    /// The shoulder (joint 1) and the elbow (joint 2), world frame ([`crate::model::arm_joints`]).
    pub shoulder: Vec2,
    pub elbow: Vec2,
    /// Loop-closure residual `ee - (x_o + R rho)`.
    pub closure: Vec2,
    /// `M~ nu`: the agent's generalized momentum (its kinetic energy is `1/2 nu . M~ nu`).
    pub momentum: Nu,
    /// `d^T Lambda d`, kg: the end-effector's operational-space inertia `Lambda = (J M~^-1 J^T)^-1`
    /// along the unit vector `d` from the payload's reference point to the grasp point (along
    /// the bar for two agents; 0 for a grasp at the reference point): the `lambda` of the force
    /// loop (`docs/control.md`).
    pub inertia_along_grasp: f64,
}

impl Workspace {
    /// A workspace of the scalar kernel (the reference path) for N agents.
    pub fn new(n: usize) -> Self {
        Self::sized(n, 1)
    }

    /// The scalar workspace of `systems` collectives of N agents each.
    fn sized(n: usize, systems: usize) -> Self {
        let total = n * systems;
        Workspace {
            kernel: Kernel::Scalar,
            scalar: Chunks::new(&[], systems, total),
            lanes: Chunks::default(),
            systems: vec![PayloadSystem::default(); systems],
            workers: None,
            grasp_forces: vec![Vec2::zeros(); total],
            agents: vec![AgentEvaluation::default(); total],
        }
    }

    /// A workspace for `collective` on the kernel build `kernel` (the lane builds hold the
    /// agents' parameters side by side, so the workspace belongs to this collective).
    pub fn for_kernel(collective: &Collective, kernel: Kernel) -> Self {
        Self::for_collectives(std::slice::from_ref(collective), kernel)
    }

    /// A workspace for the collectives `cs`, all of the same size, evaluated together
    /// ([`evaluate_collectives`]): the agents of all of them one after another, four to a
    /// chunk on the lane builds, so that a chunk may hold agents of two collectives.
    pub(crate) fn for_collectives(cs: &[Collective], kernel: Kernel) -> Self {
        let n = cs.first().map_or(0, Collective::len);
        let mut ws = Workspace::sized(n, cs.len());
        if kernel != Kernel::Scalar {
            let total = n * cs.len();
            ws.kernel = kernel;
            ws.scalar = Chunks::default();
            ws.lanes = Chunks::new(cs, cs.len(), total.div_ceil(F64x4::LANES));
        }
        ws
    }

    /// The payload acceleration of the last evaluation (of the first collective).
    pub fn payload_acceleration(&self) -> Vec3 {
        self.systems[0].acc
    }

    /// Takes collective `s`'s failure of the evaluations since the last take, if it had one
    /// (the first in the evaluations' order).
    pub(crate) fn take_failure(&mut self, s: usize) -> Option<Error> {
        self.systems[s].failure.take()
    }

    /// The kernel build this workspace runs.
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// Splits the agents over `workers`' threads within each evaluation (`None`: the calling
    /// thread only). The results do not depend on it.
    pub fn set_workers(&mut self, workers: Option<Arc<Workers>>) {
        self.workers = workers;
    }
}

/// The layout of a collective state (the views below do not depend on N).
const LAYOUT: StateLayout = StateLayout::collective(0);

/// Views of a flat collective state.
#[inline]
pub fn payload_pose(x: &[f64]) -> Vec3 {
    LAYOUT.payload_pose(x)
}
#[inline]
pub fn payload_twist(x: &[f64]) -> Vec3 {
    LAYOUT.payload_twist(x)
}
#[inline]
pub fn agent_q(x: &[f64], i: usize) -> Q {
    LAYOUT.q(x, i)
}
#[inline]
pub fn agent_nu(x: &[f64], i: usize) -> Nu {
    LAYOUT.nu(x, i)
}

/// Loop-closure residual of agent i: `ee_i - (x_o + R(psi) rho_i)` and its rate.
pub struct Closure {
    pub residual: Vec2,
    pub rate: Vec2,
}

impl Collective {
    /// Number of agents N.
    pub fn len(&self) -> usize {
        self.agents.len()
    }

    /// No agents?
    pub fn is_empty(&self) -> bool {
        self.agents.is_empty()
    }

    /// State length `6 + 11 N`.
    pub fn state_len(&self) -> usize {
        StateLayout::collective(self.len()).len()
    }

    /// Checks agents, payload and grasps are physical and N >= 2.
    pub fn validate(&self) -> Result<()> {
        if self.agents.len() < 2 {
            return Err(Error::TooFewAgents {
                got: self.agents.len(),
            });
        }
        if self.grasps.len() != self.agents.len() {
            return Err(Error::SizeMismatch {
                quantity: "grasps".into(),
                expected: format!("{} grasp points (one per agent)", self.agents.len()),
                got: format!("{}", self.grasps.len()),
            });
        }
        for p in &self.agents {
            p.validate()?;
        }
        self.payload.validate("payload")?;
        for (n, v) in [
            ("closure.alpha", self.baumgarte.alpha),
            ("closure.beta", self.baumgarte.beta),
        ] {
            if !(v.is_finite() && (0.0..=crate::model::params::MAX_PARAM_MAGNITUDE).contains(&v)) {
                return Err(Error::InvalidParameter {
                    name: n.into(),
                    value: v,
                    requirement: "finite, non-negative and at most 1e12 (1/s)",
                });
            }
        }
        Ok(())
    }

    /// The closure residual of agent i at state `x`.
    pub fn closure(&self, x: &[f64], i: usize) -> Closure {
        let (pose, twist) = (payload_pose(x), payload_twist(x));
        let (q, nu) = (agent_q(x, i), agent_nu(x, i));
        let ee = crate::model::end_effector(&self.agents[i], &q, &nu);
        let r = rotate(pose.z, self.grasps[i]);
        Closure {
            residual: ee.position - (Vec2::new(pose.x, pose.y) + r),
            rate: ee.jacobian * nu - (Vec2::new(twist.x, twist.y) + perp(r) * twist.z),
        }
    }

    /// Kinetic energy of the whole collective, J.
    pub fn kinetic_energy(&self, x: &[f64]) -> f64 {
        let tw = payload_twist(x);
        let mut e = 0.5 * self.payload.mass * (tw.x * tw.x + tw.y * tw.y)
            + 0.5 * self.payload.inertia * tw.z * tw.z;
        for (i, p) in self.agents.iter().enumerate() {
            e += crate::model::kinetic_energy(p, &agent_q(x, i), &agent_nu(x, i));
        }
        e
    }

    /// Forward dynamics: `xdot` for motor torques `tau` (one per agent). Fills `ws.grasp_forces`
    /// and `ws.payload_acceleration`. O(N), allocation-free. [`prepare`](Self::prepare) then
    /// [`finish`](Self::finish), fused ([`evaluate`](Self::evaluate)).
    pub fn forward_dynamics(
        &self,
        x: &[f64],
        tau: &[Nu],
        ws: &mut Workspace,
        xdot: &mut [f64],
    ) -> Result<()> {
        self.evaluate(x, tau, ws, Some(xdot))
    }

    /// [`prepare`](Self::prepare) then [`finish`](Self::finish) at state `x` for `tau`, bitwise
    /// the same, with the torque half's first part run in the preparation's pass over the chunks
    /// while each chunk's terms are still in the cache: two passes over the chunks instead of
    /// three.
    pub fn evaluate(
        &self,
        x: &[f64],
        tau: &[Nu],
        ws: &mut Workspace,
        xdot: Option<&mut [f64]>,
    ) -> Result<()> {
        self.dispatch(
            x,
            ws,
            Half::Both {
                tau,
                xdot,
                records: true,
            },
        )
    }

    /// The state derivative `xdot` alone, as [`forward_dynamics`](Self::forward_dynamics) gives
    /// it (the same bits, `ws.grasp_forces` and `ws.payload_acceleration` filled), but without
    /// filling `ws.agents` (left as they were): for the integrator's inner stages, whose
    /// records nothing reads.
    pub fn derivative(
        &self,
        x: &[f64],
        tau: &[Nu],
        ws: &mut Workspace,
        xdot: &mut [f64],
    ) -> Result<()> {
        self.dispatch(
            x,
            ws,
            Half::Both {
                tau,
                xdot: Some(xdot),
                records: false,
            },
        )
    }

    /// The torque-free half of the forward dynamics at state `x`: every agent's reduced terms,
    /// the factorization of M~, `Lambda`, the closure terms, and the payload system
    /// `M_o + sum W Lambda W^T` factorized. Fills `ws.agents`. [`finish`](Self::finish) then
    /// gives the accelerations and grasp forces for any torques at this state.
    pub fn prepare(&self, x: &[f64], ws: &mut Workspace) -> Result<()> {
        self.dispatch(x, ws, Half::Prepare)
    }

    /// The torque half at the state of the last [`prepare`](Self::prepare) (`x` must be that
    /// state): the payload acceleration and grasp forces for `tau` (`ws`), and, if `xdot` is
    /// given, the whole state derivative.
    pub fn finish(
        &self,
        x: &[f64],
        tau: &[Nu],
        ws: &mut Workspace,
        xdot: Option<&mut [f64]>,
    ) -> Result<()> {
        self.dispatch(x, ws, Half::Finish { tau, xdot })
    }

    /// `half` on the workspace's kernel build; the first failure is the error.
    fn dispatch(&self, x: &[f64], ws: &mut Workspace, half: Half<'_>) -> Result<()> {
        evaluate_collectives(std::slice::from_ref(self), x, ws, half);
        ws.take_failure(0).map_or(Ok(()), Err)
    }

    /// What agent i's sensors read at state `x`, with its wrist force reading `wrist_force`.
    pub fn sensors(&self, x: &[f64], i: usize, wrist_force: Vec2) -> AgentSensors {
        let (q, nu) = (agent_q(x, i), agent_nu(x, i));
        let pose = payload_pose(x);
        let twist = payload_twist(x);
        // passive grasp joint: payload heading relative to link 2
        let link2_angle = link2_heading(&q);
        let link2_rate = link2_yaw_rate(&self.agents[i], &nu);
        AgentSensors {
            own: Sensors { q, nu, wrist_force },
            grasp_angle: wrap_angle(pose.z - link2_angle),
            grasp_rate: twist.z - link2_rate,
        }
    }
}

/// The payload's pose and twist as every lane sees them.
#[derive(Debug, Clone, Copy)]
struct PayloadLanes<T: Real> {
    p_o: V2<T>,
    v_o: V2<T>,
    psid: T,
    rot: Rot2<T>,
    /// `psidot^2`, `2 alpha`, `beta^2`, computed once in f64 as the scalar path does.
    psid2: T,
    alpha2: T,
    beta2: T,
}

/// What one call asks of the forward dynamics ([`Collective::dispatch`]).
pub(crate) enum Half<'a> {
    /// [`Collective::prepare`].
    Prepare,
    /// [`Collective::finish`].
    Finish {
        tau: &'a [Nu],
        xdot: Option<&'a mut [f64]>,
    },
    /// Both, fused ([`Collective::evaluate`]); `records`: fill `ws.agents`.
    Both {
        tau: &'a [Nu],
        xdot: Option<&'a mut [f64]>,
        records: bool,
    },
}

/// A chunk's grasp forces into its agents' slots.
#[inline(always)]
fn scatter_forces<T: Real>(force: &V2<T>, forces: &mut [Vec2]) {
    for (lane, f) in forces.iter_mut().enumerate() {
        *f = lane_v2(force, lane);
    }
}

/// Lane `k`'s agent in chunk `chunk` (the last chunk's spare lanes repeat the last agent).
#[inline(always)]
fn lane_agent<T: Real>(n: usize, chunk: usize, k: usize) -> usize {
    (chunk * T::LANES + k).min(n - 1)
}

/// Lanes of chunk `chunk` that hold an agent.
#[inline(always)]
fn valid_lanes<T: Real>(n: usize, chunk: usize) -> usize {
    (n - chunk * T::LANES).min(T::LANES)
}

#[inline(always)]
fn lane_v2<T: Real>(v: &V2<T>, k: usize) -> Vec2 {
    Vec2::new(v.x.lane(k), v.y.lane(k))
}

#[inline(always)]
fn lane_v3<T: Real>(v: &V3<T>, k: usize) -> Vec3 {
    Vec3::new(v[0].lane(k), v[1].lane(k), v[2].lane(k))
}

/// The state-dependent inputs of every chunk's preparation, and the torques if the torque
/// half's first part runs in the same pass.
struct PrepareInputs<'a, T: Real, C: Count> {
    count: C,
    cs: &'a [Collective],
    /// Agents per collective.
    n: usize,
    x: &'a [f64],
    params: &'a [WmmParams<T>],
    grasps: &'a [V2<T>],
    systems: &'a [PayloadSystem],
    /// Each collective's payload in every lane ([`Chunks::pays`]).
    pays: &'a [PayloadLanes<T>],
    tau: Option<&'a [Nu]>,
    /// The evaluation fills `ws.agents`: compute what only they (the record) read.
    fill: bool,
}

/// How many collectives an evaluation runs: [`One`], known when compiling, for a run alone
/// (the kernels then compile to the one collective's code), or [`Many`] for a batch.
trait Count: Copy + Send + Sync {
    fn get(self) -> usize;
}

/// One collective.
#[derive(Clone, Copy)]
struct One;

impl Count for One {
    #[inline(always)]
    fn get(self) -> usize {
        1
    }
}

/// A batch's collectives.
#[derive(Clone, Copy)]
struct Many(usize);

impl Count for Many {
    #[inline(always)]
    fn get(self) -> usize {
        self.0
    }
}

/// The collective (index into the payload systems) of agent `g` of collectives of `n` agents.
#[inline(always)]
fn system_of(count: impl Count, n: usize, g: usize) -> usize {
    if count.get() == 1 || g < n {
        0
    } else {
        g / n
    }
}

/// Offset of agent `g`'s `q` in the state of `count` collectives (their payloads first).
#[inline(always)]
fn agent_offset(count: impl Count, g: usize) -> usize {
    PAYLOAD_STATE * count.get() + AGENT_STATE * g
}

impl<T: Real> PayloadLanes<T> {
    /// One payload in every lane.
    #[inline(always)]
    fn splat(p: &PayloadScalars) -> Self {
        Self::gather(|_| p)
    }

    /// Each lane's payload: lane k's of `pay(k)`.
    #[inline(always)]
    fn gather<'a>(pay: impl Fn(usize) -> &'a PayloadScalars) -> Self {
        PayloadLanes {
            p_o: V2::new(T::from_fn(|k| pay(k).p_o.x), T::from_fn(|k| pay(k).p_o.y)),
            v_o: V2::new(T::from_fn(|k| pay(k).v_o.x), T::from_fn(|k| pay(k).v_o.y)),
            psid: T::from_fn(|k| pay(k).psid),
            rot: Rot2 {
                c: T::from_fn(|k| pay(k).cos),
                s: T::from_fn(|k| pay(k).sin),
            },
            psid2: T::from_fn(|k| pay(k).psid2),
            alpha2: T::from_fn(|k| pay(k).alpha2),
            beta2: T::from_fn(|k| pay(k).beta2),
        }
    }
}

/// The collective of chunk `ci`'s agents if they are all one collective's (collectives of
/// `n` agents, `total` agents in all).
#[inline(always)]
fn chunk_system<T: Real>(count: impl Count, n: usize, total: usize, ci: usize) -> Option<usize> {
    let first = system_of(count, n, lane_agent::<T>(total, ci, 0));
    (first == system_of(count, n, lane_agent::<T>(total, ci, T::LANES - 1))).then_some(first)
}

/// Gathers chunk `ci`'s agents from the flat state and runs the torque-free kernel on them,
/// then, if `inp.tau` is given, the torque kernel on the fresh terms. Returns what recording
/// reads.
#[inline(always)]
fn prepare_chunk_at<T: KernelReal, C: Count>(
    inp: &PrepareInputs<'_, T, C>,
    ci: usize,
    pr: &mut Prepared<T>,
    fin: &mut Finished<T>,
    part: &mut SystemPart<T>,
) -> EvaluationLanes<T> {
    let (n, count) = (inp.n, inp.count);
    let total = n * count.get();
    let x = inp.x;
    // each lane's agent, its 11 state entries bounds-checked once
    let row = |k: usize| -> &[f64; AGENT_STATE] {
        let o = agent_offset(count, lane_agent::<T>(total, ci, k));
        x[o..o + AGENT_STATE]
            .try_into()
            .expect("the state holds every agent")
    };
    // room for the widest build's lanes (a wider one fails to compile here)
    const { assert!(T::LANES <= F64x4::LANES) };
    let rows: [&[f64; AGENT_STATE]; F64x4::LANES] =
        std::array::from_fn(|k| row(k.min(T::LANES - 1)));
    let at = |j: usize| T::from_fn(|k| rows[k][j]);
    let q = V7::<T>::from_fn(|j, _| at(j));
    let nu = V4::<T>::from_fn(|j, _| at(7 + j));
    let p = T::params(inp.cs, n, inp.params, ci);
    let rho = T::grasp(inp.cs, n, inp.grasps, ci);
    let shared;
    let pay = match chunk_system::<T>(count, n, total, ci) {
        Some(s) => &inp.pays[s],
        None => {
            shared = PayloadLanes::<T>::gather(|k| {
                &inp.systems[system_of(count, n, lane_agent::<T>(total, ci, k))].pay
            });
            &shared
        }
    };
    let ev = prepare_chunk(p, &q, &nu, rho, pay, inp.fill, pr, part);
    if let Some(tau) = inp.tau {
        torque_chunk_at(pr, tau, total, ci, fin, &mut part.rhs_part);
    }
    ev
}

/// The torque half of chunk `ci` up to its part of the payload system's right-hand side.
#[inline(always)]
fn torque_chunk_at<T: KernelReal>(
    pr: &Prepared<T>,
    tau: &[Nu],
    n: usize,
    ci: usize,
    fin: &mut Finished<T>,
    rhs_part: &mut V3<T>,
) {
    let mut tau_c = V4::<T>::zeros();
    for (j, v) in tau_c.iter_mut().enumerate() {
        *v = T::from_fn(|k| tau[lane_agent::<T>(n, ci, k)][j]);
    }
    let y_free = pr.chol.forward(&(tau_c - pr.bias));
    let j_nudot_free = V2::new(
        pr.chol.inner(&pr.y0, &y_free),
        pr.chol.inner(&pr.y1, &y_free),
    );
    let [jdot_nu, centripetal, damping, stiffness] = pr.b_terms;
    let b = j_nudot_free + jdot_nu + centripetal + damping + stiffness;
    fin.y_free = y_free;
    fin.b = b;
    *rhs_part = pr.wl * b;
}

/// The grasp forces of a chunk for the payload acceleration `acc`, and `nudot` if asked.
#[inline(always)]
fn force_chunk_at<T: KernelReal>(
    pr: &Prepared<T>,
    acc: &V3<T>,
    nudot: bool,
    fin: &mut Finished<T>,
) {
    fin.force = pr.lambda * (fin.b - grasp_map(pr.r).transpose() * acc);
    if nudot {
        let y_jt = M4x2::from_columns(&[pr.y0, pr.y1]);
        fin.nudot = pr.chol.back(&(fin.y_free - y_jt * fin.force));
    }
}

/// The chunk kernels, each a [`LaneKernel`]: [`Isa::run`] runs it as a function compiled for
/// one instruction set (the pool calls it from any thread), so that its whole body, inlined
/// kernels included, is compiled for that instruction set.
struct PrepareKernel<'a, 'b, T: KernelReal, C: Count> {
    inp: &'a PrepareInputs<'b, T, C>,
    ci: usize,
    pr: &'a mut Prepared<T>,
    fin: &'a mut Finished<T>,
    part: &'a mut SystemPart<T>,
}

impl<T: KernelReal, C: Count> LaneKernel for PrepareKernel<'_, '_, T, C> {
    type Output = EvaluationLanes<T>;
    #[inline(always)]
    fn run(self) -> EvaluationLanes<T> {
        prepare_chunk_at(self.inp, self.ci, self.pr, self.fin, self.part)
    }
}

/// [`torque_chunk_at`] as a kernel.
struct TorqueKernel<'a, T: KernelReal> {
    pr: &'a Prepared<T>,
    tau: &'a [Nu],
    n: usize,
    ci: usize,
    fin: &'a mut Finished<T>,
    rhs_part: &'a mut V3<T>,
}

impl<T: KernelReal> LaneKernel for TorqueKernel<'_, T> {
    type Output = ();
    #[inline(always)]
    fn run(self) {
        torque_chunk_at(self.pr, self.tau, self.n, self.ci, self.fin, self.rhs_part)
    }
}

/// [`force_chunk_at`] as a kernel.
struct ForceKernel<'a, T: KernelReal> {
    pr: &'a Prepared<T>,
    acc: &'a V3<T>,
    nudot: bool,
    fin: &'a mut Finished<T>,
}

impl<T: KernelReal> LaneKernel for ForceKernel<'_, T> {
    type Output = ();
    #[inline(always)]
    fn run(self) {
        force_chunk_at(self.pr, self.acc, self.nudot, self.fin)
    }
}

/// `half` for the collectives `cs` (all of the same size) at the state `x` of all of them
/// (their payloads' entries first, 6 each, then all their agents, 11 each), on the workspace's
/// kernel build. Each collective's first failure goes to its payload system
/// ([`Workspace::take_failure`]) and ends only its own evaluation: the others' results are what
/// each would give alone, bit for bit (the lanes do not mix, and each payload system sums its
/// own agents in their order).
pub(crate) fn evaluate_collectives(
    cs: &[Collective],
    x: &[f64],
    ws: &mut Workspace,
    half: Half<'_>,
) {
    match cs.len() {
        1 => on_kernel(One, cs, x, ws, half),
        k => on_kernel(Many(k), cs, x, ws, half),
    }
}

/// [`evaluate_collectives`] on the workspace's kernel build.
#[inline(always)]
fn on_kernel(count: impl Count, cs: &[Collective], x: &[f64], ws: &mut Workspace, half: Half<'_>) {
    match ws.kernel {
        Kernel::Scalar => evaluate_all::<f64, _>(Baseline, count, cs, x, ws, half),
        Kernel::Lanes => evaluate_all::<F64x4, _>(Baseline, count, cs, x, ws, half),
        Kernel::LanesAvx2 => match Avx2::detect() {
            Some(avx2) => evaluate_all::<F64x4, _>(avx2, count, cs, x, ws, half),
            None => evaluate_all::<F64x4, _>(Baseline, count, cs, x, ws, half),
        },
    }
}

/// [`evaluate_collectives`] for one kernel build: the preparation (with the torque half's
/// first part if the torques are known), then the torque half unless every collective failed.
#[inline(always)]
fn evaluate_all<T: KernelReal, I: Isa>(
    isa: I,
    count: impl Count,
    cs: &[Collective],
    x: &[f64],
    ws: &mut Workspace,
    half: Half<'_>,
) {
    match half {
        Half::Prepare => prepare_all::<T, I>(isa, count, cs, x, None, true, ws),
        Half::Finish { tau, xdot } => finish_all::<T, I>(isa, count, cs, x, tau, false, ws, xdot),
        Half::Both { tau, xdot, records } => {
            prepare_all::<T, I>(isa, count, cs, x, Some(tau), records, ws);
            if ws.systems.iter().any(|s| s.failure.is_none()) {
                finish_all::<T, I>(isa, count, cs, x, tau, true, ws, xdot);
            }
        }
    }
}

/// [`Collective::prepare`] for one kernel build; with `tau`, also the torque half's first part
/// for it (each payload system's right-hand side `sum W Lambda b`). Fills the agents' records if
/// `records`.
#[inline(always)]
fn prepare_all<T: KernelReal, I: Isa>(
    isa: I,
    count: impl Count,
    cs: &[Collective],
    x: &[f64],
    tau: Option<&[Nu]>,
    records: bool,
    ws: &mut Workspace,
) {
    let n = cs[0].len();
    let total = n * count.get();
    let Workspace {
        scalar,
        lanes,
        agents,
        systems,
        workers,
        ..
    } = ws;
    for (s, (c, sys)) in cs.iter().zip(systems.iter_mut()).enumerate() {
        let p = PAYLOAD_STATE * s;
        let (pose, twist) = (payload_pose(&x[p..]), payload_twist(&x[p..]));
        let rot = Rot2::new(pose.z);
        let (alpha, beta) = (c.baumgarte.alpha, c.baumgarte.beta);
        sys.pay = PayloadScalars {
            p_o: pose.xy(),
            v_o: twist.xy(),
            psid: twist.z,
            cos: rot.c,
            sin: rot.s,
            psid2: twist.z * twist.z,
            alpha2: 2.0 * alpha,
            beta2: beta * beta,
        };
    }
    let workers = workers.as_deref();
    let Chunks {
        params,
        grasps,
        prepared,
        finished,
        parts,
        pays,
        ..
    } = T::pick(scalar, lanes);
    for (lanes, sys) in pays.iter_mut().zip(systems.iter()) {
        *lanes = PayloadLanes::splat(&sys.pay);
    }
    let inp = PrepareInputs {
        count,
        cs,
        n,
        x,
        params,
        grasps,
        systems,
        pays,
        tau,
        fill: records,
    };
    // each chunk writes only its own slots and its agents' records: the chunks are independent
    let records = Groups {
        slice: &mut agents[..],
        stride: T::LANES,
    };
    for_each_part(
        workers,
        (
            (&mut prepared[..], &mut finished[..]),
            (&mut parts[..], records),
        ),
        |ci, ((pr, fin), (part, records))| {
            let ev = isa.run(PrepareKernel {
                inp: &inp,
                ci,
                pr: &mut pr[0],
                fin: &mut fin[0],
                part: &mut part[0],
            });
            if !inp.fill {
                return;
            }
            for (lane, out) in records.iter_mut().enumerate() {
                *out = AgentEvaluation {
                    ee: lane_v2(&ev.ee, lane),
                    lookahead: lane_v2(&ev.lookahead, lane),
                    shoulder: lane_v2(&ev.shoulder, lane),
                    elbow: lane_v2(&ev.elbow, lane),
                    closure: lane_v2(&ev.closure, lane),
                    momentum: Nu::new(
                        ev.momentum[0].lane(lane),
                        ev.momentum[1].lane(lane),
                        ev.momentum[2].lane(lane),
                        ev.momentum[3].lane(lane),
                    ),
                    inertia_along_grasp: ev.inertia_along_grasp.lane(lane),
                };
            }
        },
    );
    // in agent order, as one agent at a time would: each collective's first failure, its
    // payload system and (with the torques) its right-hand side, in one pass over the chunks,
    // each chunk's lanes taken collective by collective
    for (c, sys) in cs.iter().zip(systems.iter_mut()) {
        (sys.k, sys.rhs) = (c.payload.mass_matrix(), Vec3::zeros());
    }
    for (ci, part) in parts.iter().enumerate() {
        let valid = valid_lanes::<T>(total, ci);
        let mut lane = 0;
        while lane < valid {
            let g = ci * T::LANES + lane;
            let s = system_of(count, n, g);
            // this chunk's lanes of collective s: lane..end
            let end = valid.min((s + 1) * n - ci * T::LANES);
            let sys = &mut systems[s];
            let mine = ((1u32 << end) - 1) & !((1u32 << lane) - 1);
            let bad = (part.bad_chol | part.bad_lambda) & mine;
            if sys.failure.is_some() {
            } else if bad != 0 {
                let first = bad.trailing_zeros();
                let i = ci * T::LANES + first as usize - s * n;
                sys.failure = Some(if part.bad_chol & (1 << first) != 0 {
                    Error::NonFinite {
                        quantity: format!("state of agent {i}"),
                    }
                } else {
                    Error::Singular {
                        what: format!("J M~^-1 J^T of agent {i}"),
                    }
                });
            } else {
                // summed in locals, in the same order
                let (mut k, mut rhs) = (sys.k, sys.rhs);
                for l in lane..end {
                    let mut m = Mat3::zeros();
                    for (to, from) in m.iter_mut().zip(part.k_part.iter()) {
                        *to = from.lane(l);
                    }
                    k += m;
                    if tau.is_some() {
                        rhs += lane_v3(&part.rhs_part, l);
                    }
                }
                (sys.k, sys.rhs) = (k, rhs);
            }
            lane = end;
        }
    }
    for sys in systems.iter_mut().filter(|s| s.failure.is_none()) {
        match Ldl::<3>::new(&sys.k) {
            Some(ldl) => sys.ldl = ldl,
            None => {
                sys.failure = Some(Error::Singular {
                    what: "payload system M_o + sum W Lambda W^T".into(),
                })
            }
        }
    }
}

/// What recording reads of one chunk, lane by lane.
#[derive(Debug, Clone, Copy, Default)]
struct EvaluationLanes<T: Real> {
    ee: V2<T>,
    lookahead: V2<T>,
    shoulder: V2<T>,
    elbow: V2<T>,
    closure: V2<T>,
    momentum: V4<T>,
    inertia_along_grasp: T,
}

/// The torque-free half for one chunk into `pr`; its part of the payload system and its
/// failures go to `part`. Returns what recording reads (the arm's joints only with `fill`).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn prepare_chunk<T: Real>(
    p: &WmmParams<T>,
    q: &V7<T>,
    nu: &V4<T>,
    rho: V2<T>,
    pay: &PayloadLanes<T>,
    fill: bool,
    pr: &mut Prepared<T>,
    part: &mut SystemPart<T>,
) -> EvaluationLanes<T> {
    let (t, kin) = terms_and_kinematics(p, q, nu);
    let (chol, bad_chol) = Ldl::<4, T>::factor(&t.mass);
    let j = &t.ee.jacobian;
    // M~^-1 = L^-T D^-1 L^-1: J M~^-1 J^T needs only the forward halves
    let (y0, y1) = (
        chol.forward(&j.row(0).transpose()),
        chol.forward(&j.row(1).transpose()),
    );
    let c01 = chol.inner(&y0, &y1);
    let compliance = M2::new(chol.inner(&y0, &y0), c01, c01, chol.inner(&y1, &y1));
    let (lambda, bad_lambda) = inverse2_lanes(&compliance);
    let r = pay.rot.apply(rho);
    let phi = t.ee.position - (pay.p_o + r);
    let phid = j * nu - (pay.v_o + perp(r) * pay.psid);
    let w = grasp_map(r);
    let wl = w * lambda;
    // a grasp at the reference point itself has no direction: 0 then
    let norm = (r.x * r.x + r.y * r.y).sqrt();
    let d = r / norm;
    let inertia = T::zero_where_not_above_zero(norm, d.dot(&(lambda * d)));
    part.k_part = mul_abt(&wl, &w);
    part.bad_chol = bad_chol;
    part.bad_lambda = bad_lambda;
    pr.chol = chol;
    pr.bias = t.bias;
    pr.y0 = y0;
    pr.y1 = y1;
    pr.lambda = lambda;
    pr.r = r;
    pr.wl = wl;
    pr.b_terms = [t.ee.bias, r * pay.psid2, phid * pay.alpha2, phi * pay.beta2];
    pr.qdot = t.qdot;
    let (shoulder, elbow) = if fill {
        kin.arm_joints()
    } else {
        (V2::zeros(), V2::zeros())
    };
    EvaluationLanes {
        ee: t.ee.position,
        lookahead: t.lookahead.position,
        shoulder,
        elbow,
        closure: phi,
        momentum: mul4(&t.mass, nu),
        inertia_along_grasp: inertia,
    }
}

/// [`Collective::finish`] for one kernel build; `fused`: the preparation computed the payload
/// systems' right-hand sides for `tau` ([`prepare_all`]), else the torque pass runs here. A
/// collective that failed gets no acceleration (zero) and its agents' results mean nothing.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn finish_all<T: KernelReal, I: Isa>(
    isa: I,
    count: impl Count,
    cs: &[Collective],
    x: &[f64],
    tau: &[Nu],
    fused: bool,
    ws: &mut Workspace,
    mut xdot: Option<&mut [f64]>,
) {
    let n = cs[0].len();
    let total = n * count.get();
    let Workspace {
        scalar,
        lanes,
        systems,
        grasp_forces,
        workers,
        ..
    } = ws;
    let workers = workers.as_deref();
    let Chunks {
        prepared,
        finished,
        parts,
        accs,
        ..
    } = T::pick(scalar, lanes);
    let prepared = &*prepared;
    if !fused {
        for_each_part(
            workers,
            (&mut finished[..], &mut parts[..]),
            |ci, (fin, part)| {
                isa.run(TorqueKernel {
                    pr: &prepared[ci],
                    tau,
                    n: total,
                    ci,
                    fin: &mut fin[0],
                    rhs_part: &mut part[0].rhs_part,
                })
            },
        );
        for (s, sys) in systems.iter_mut().enumerate() {
            let mut rhs = Vec3::zeros();
            for g in s * n..(s + 1) * n {
                rhs += lane_v3(&parts[g / T::LANES].rhs_part, g % T::LANES);
            }
            sys.rhs = rhs;
        }
    }
    for sys in systems.iter_mut() {
        sys.acc = match sys.failure {
            None => sys.ldl.solve(&sys.rhs),
            Some(_) => Vec3::zeros(),
        };
    }
    if let Some(xd) = xdot.as_deref_mut() {
        for (s, sys) in systems.iter().enumerate() {
            let p = PAYLOAD_STATE * s;
            let twist = payload_twist(&x[p..]);
            xd[p..p + 3].copy_from_slice(twist.as_slice());
            xd[p + 3..p + 6].copy_from_slice(sys.acc.as_slice());
        }
    }
    for (lanes, sys) in accs.iter_mut().zip(systems.iter()) {
        *lanes = V3::new(
            T::splat(sys.acc.x),
            T::splat(sys.acc.y),
            T::splat(sys.acc.z),
        );
    }
    let (systems, accs) = (&*systems, &*accs);
    // each lane's payload acceleration: its collective's, gathered only in a shared chunk
    let acc_at = |ci: usize| match chunk_system::<T>(count, n, total, ci) {
        Some(s) => accs[s],
        None => {
            let acc = |k: usize| &systems[system_of(count, n, lane_agent::<T>(total, ci, k))].acc;
            V3::new(
                T::from_fn(|k| acc(k).x),
                T::from_fn(|k| acc(k).y),
                T::from_fn(|k| acc(k).z),
            )
        }
    };
    let forces = Groups {
        slice: &mut grasp_forces[..],
        stride: T::LANES,
    };
    match xdot {
        Some(xd) => {
            let rates = Groups {
                slice: &mut xd[agent_offset(count, 0)..],
                stride: T::LANES * AGENT_STATE,
            };
            for_each_part(
                workers,
                (&mut finished[..], forces, rates),
                |ci, (fin, forces, rates)| {
                    let (pr, fin) = (&prepared[ci], &mut fin[0]);
                    isa.run(ForceKernel {
                        pr,
                        acc: &acc_at(ci),
                        nudot: true,
                        fin,
                    });
                    scatter_forces(&fin.force, forces);
                    for (lane, xd) in rates.chunks_exact_mut(AGENT_STATE).enumerate() {
                        let (q_rate, nu_rate) = xd.split_at_mut(7);
                        for (to, from) in q_rate.iter_mut().zip(pr.qdot.iter()) {
                            *to = from.lane(lane);
                        }
                        for (to, from) in nu_rate.iter_mut().zip(fin.nudot.iter()) {
                            *to = from.lane(lane);
                        }
                    }
                },
            );
        }
        None => for_each_part(workers, (&mut finished[..], forces), |ci, (fin, forces)| {
            let fin = &mut fin[0];
            isa.run(ForceKernel {
                pr: &prepared[ci],
                acc: &acc_at(ci),
                nudot: false,
                fin,
            });
            scatter_forces(&fin.force, forces);
        }),
    }
}
