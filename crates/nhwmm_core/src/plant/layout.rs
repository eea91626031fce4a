//! The flat state of the analytic plants, in one place: the payload's pose `[x_o, y_o, psi]` and
//! twist (if there is a payload), then per agent `q` (7) and `nu` (4). Length `6 + 11 N` for the
//! closed chain, 11 for one free agent.

use crate::math::{Nu, Vec3, Q};

/// State entries of the payload (pose and twist).
pub const PAYLOAD_STATE: usize = 6;
/// State entries of one agent (`q` and `nu`).
pub const AGENT_STATE: usize = 11;

/// Where each quantity sits in a flat state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StateLayout {
    /// Number of agents N.
    pub agents: usize,
    /// Is there a payload (pose and twist ahead of the agents)?
    pub payload: bool,
}

impl StateLayout {
    /// N agents holding one payload.
    pub const fn collective(agents: usize) -> Self {
        StateLayout {
            agents,
            payload: true,
        }
    }

    /// One agent, no payload.
    pub const fn single() -> Self {
        StateLayout {
            agents: 1,
            payload: false,
        }
    }

    /// Entries before the first agent.
    #[inline]
    pub const fn payload_len(&self) -> usize {
        if self.payload {
            PAYLOAD_STATE
        } else {
            0
        }
    }

    /// State length.
    #[inline]
    pub const fn len(&self) -> usize {
        self.payload_len() + AGENT_STATE * self.agents
    }

    /// No entries?
    #[inline]
    pub const fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Offset of agent i's `q`; its `nu` follows at `+ 7`.
    #[inline]
    pub const fn agent(&self, i: usize) -> usize {
        self.payload_len() + AGENT_STATE * i
    }

    /// Agent i's `q`.
    #[inline]
    pub fn q(&self, x: &[f64], i: usize) -> Q {
        let o = self.agent(i);
        Q::from_column_slice(&x[o..o + 7])
    }

    /// Agent i's `nu`.
    #[inline]
    pub fn nu(&self, x: &[f64], i: usize) -> Nu {
        let o = self.agent(i) + 7;
        Nu::from_column_slice(&x[o..o + 4])
    }

    /// The payload pose `[x_o, y_o, psi]` (the layout must have a payload).
    #[inline]
    pub fn payload_pose(&self, x: &[f64]) -> Vec3 {
        debug_assert!(self.payload);
        Vec3::new(x[0], x[1], x[2])
    }

    /// The payload twist (the layout must have a payload).
    #[inline]
    pub fn payload_twist(&self, x: &[f64]) -> Vec3 {
        debug_assert!(self.payload);
        Vec3::new(x[3], x[4], x[5])
    }

    /// What entry `index` is, as divergence messages name it: the quantity (`payload pose[2]`,
    /// `q[5]`, `nu[0]`) and the agent it belongs to (`None` for the payload).
    pub fn name(&self, index: usize) -> (String, Option<usize>) {
        let p = self.payload_len();
        if index < p {
            if index < 3 {
                (format!("payload pose[{index}]"), None)
            } else {
                (format!("payload twist[{}]", index - 3), None)
            }
        } else {
            let (i, j) = ((index - p) / AGENT_STATE, (index - p) % AGENT_STATE);
            if j < 7 {
                (format!("q[{j}]"), Some(i))
            } else {
                (format!("nu[{}]", j - 7), Some(i))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_entry_is_named_where_the_views_read_it() {
        for layout in [StateLayout::collective(3), StateLayout::single()] {
            let x: Vec<f64> = (0..layout.len()).map(|k| k as f64).collect();
            for i in 0..layout.agents {
                let (q, nu) = (layout.q(&x, i), layout.nu(&x, i));
                for j in 0..7 {
                    assert_eq!(layout.name(q[j] as usize), (format!("q[{j}]"), Some(i)));
                }
                for j in 0..4 {
                    assert_eq!(layout.name(nu[j] as usize), (format!("nu[{j}]"), Some(i)));
                }
            }
            if layout.payload {
                let (p, t) = (layout.payload_pose(&x), layout.payload_twist(&x));
                for j in 0..3 {
                    assert_eq!(layout.name(p[j] as usize).0, format!("payload pose[{j}]"));
                    assert_eq!(layout.name(t[j] as usize).0, format!("payload twist[{j}]"));
                }
            }
        }
        assert_eq!(StateLayout::collective(2).len(), 28);
        assert_eq!(StateLayout::single().len(), 11);
    }
}
