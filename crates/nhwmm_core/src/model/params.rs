//! Physical parameters of one NH-WMM (Table 1 of the paper, plus the values it leaves out).
//!
//! Every value the paper does not give is a documented choice; see `docs/parameters.md`.

use crate::error::{Error, Result};

/// Parameters of one nonholonomic wheeled mobile manipulator, SI units.
///
/// Defaults are Table 1 of the paper where it gives a value; the rest is marked "choice".
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WmmParams<T = f64> {
    /// Mass of the mobile base body without wheels, kg. Table 1: 17.25.
    pub base_mass: T,
    /// Yaw inertia of the base body about its CM, kg m^2. Table 1: 0.297.
    pub base_inertia: T,
    /// d: the wheel axle centre lies this far behind the base CM, m (negative: the CM is behind
    /// the axle; either sign is valid). Table 1: 0.116.
    pub cm_offset: T,
    /// r: wheel radius, m. Table 1: 0.0508.
    pub wheel_radius: T,
    /// b: half the distance between the wheels, m. Choice: 0.17 (a 0.32 m square platform
    /// matches the base mass and yaw inertia).
    pub half_track: T,
    /// Mass of one wheel, kg. Table 1: 0.159.
    pub wheel_mass: T,
    /// Inertia of one wheel about its axle, kg m^2. Table 1: 2.0e-4 (= m r^2 / 2).
    pub wheel_spin_inertia: T,
    /// Inertia of one wheel about a vertical diameter, kg m^2. Choice: m r^2 / 4 (thin disc).
    pub wheel_diam_inertia: T,
    /// The arm's shoulder (joint 1) is this far ahead of the base CM, m. Choice: 0.100 (at P_a).
    pub mount_offset: T,
    /// L: the look-ahead point P_a is this far ahead of the base CM, m. Table 1: 0.100.
    pub lookahead: T,
    /// l_1, m. Table 1: 0.514.
    pub link1_length: T,
    /// kg. Table 1: 2.56.
    pub link1_mass: T,
    /// Yaw inertia of link 1 about its CM, kg m^2. Table 1: 0.148.
    pub link1_inertia: T,
    /// Distance of link 1's CM from joint 1, m. Choice: mid-link, 0.257.
    pub link1_com: T,
    /// l_2, m. Table 1: 0.362.
    pub link2_length: T,
    /// kg. Table 1: 1.07.
    pub link2_mass: T,
    /// Yaw inertia of link 2 about its CM, kg m^2. Table 1: 0.0228.
    pub link2_inertia: T,
    /// Distance of link 2's CM from joint 2, m. Choice: mid-link, 0.181.
    pub link2_com: T,
}

impl Default for WmmParams {
    fn default() -> Self {
        let wheel_mass = 0.159;
        let wheel_radius = 0.0508;
        WmmParams {
            base_mass: 17.25,
            base_inertia: 0.297,
            cm_offset: 0.116,
            wheel_radius,
            half_track: 0.17,
            wheel_mass,
            wheel_spin_inertia: 2.0e-4,
            wheel_diam_inertia: wheel_mass * wheel_radius * wheel_radius / 4.0,
            mount_offset: 0.100,
            lookahead: 0.100,
            link1_length: 0.514,
            link1_mass: 2.56,
            link1_inertia: 0.148,
            link1_com: 0.257,
            link2_length: 0.362,
            link2_mass: 1.07,
            link2_inertia: 0.0228,
            link2_com: 0.181,
        }
    }
}

/// Calls `$m!` with the field names in declaration order: the one list of names.
macro_rules! fields {
    ($m:ident) => {
        $m! {
            base_mass,
            base_inertia,
            cm_offset,
            wheel_radius,
            half_track,
            wheel_mass,
            wheel_spin_inertia,
            wheel_diam_inertia,
            mount_offset,
            lookahead,
            link1_length,
            link1_mass,
            link1_inertia,
            link1_com,
            link2_length,
            link2_mass,
            link2_inertia,
            link2_com
        }
    };
}

macro_rules! names {
    ($($f:ident),*) => { [$(stringify!($f)),*] };
}

macro_rules! gather {
    ($($f:ident),*) => {
        /// The parameters of `T::LANES` agents side by side: lane `k` holds `agent(k)`'s.
        pub fn gather<'a>(agent: impl Fn(usize) -> &'a WmmParams) -> Self {
            WmmParams { $($f: T::from_fn(|k| agent(k).$f)),* }
        }
    };
}

impl<T: crate::lanes::Real> WmmParams<T> {
    fields!(gather);
}

/// The names of the fields, in declaration order (the Python keyword names).
pub const PARAM_NAMES: [&str; 18] = fields!(names);

/// The largest magnitude a parameter may have (beyond it the mass matrix's products overflow).
pub const MAX_PARAM_MAGNITUDE: f64 = 1e12;

impl WmmParams {
    /// Reads a field by its name.
    pub fn get(&self, name: &str) -> Option<f64> {
        self.field(name).copied()
    }

    /// Writes a field by its name; `Err(Config)` for an unknown name. Call [`validate`](Self::validate) after.
    pub fn set(&mut self, name: &str, value: f64) -> Result<()> {
        match self.field_mut(name) {
            Some(f) => {
                *f = value;
                Ok(())
            }
            None => Err(Error::Config {
                key: name.to_string(),
                message: format!("unknown WMM parameter; known: {}", PARAM_NAMES.join(", ")),
            }),
        }
    }

    fn field(&self, name: &str) -> Option<&f64> {
        macro_rules! lookup {
            ($($f:ident),*) => {
                match name { $(stringify!($f) => Some(&self.$f),)* _ => None }
            };
        }
        fields!(lookup)
    }

    fn field_mut(&mut self, name: &str) -> Option<&mut f64> {
        macro_rules! lookup {
            ($($f:ident),*) => {
                match name { $(stringify!($f) => Some(&mut self.$f),)* _ => None }
            };
        }
        fields!(lookup)
    }

    /// Checks every field is physical. The error names the first offending field.
    /// Errors name the field: non-finite, above [`MAX_PARAM_MAGNITUDE`], or outside its sign.
    pub fn validate(&self) -> Result<()> {
        let positive = [
            "base_mass",
            "base_inertia",
            "wheel_radius",
            "half_track",
            "wheel_mass",
            "wheel_spin_inertia",
            "link1_length",
            "link1_mass",
            "link1_inertia",
            "link2_length",
            "link2_mass",
            "link2_inertia",
        ];
        for name in PARAM_NAMES {
            let v = self.get(name).unwrap_or(f64::NAN);
            if !v.is_finite() {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: v,
                    requirement: "finite",
                });
            }
            if v.abs() > MAX_PARAM_MAGNITUDE {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: v,
                    requirement:
                        "at most 1e12 in magnitude (the model's products must stay finite)",
                });
            }
            if positive.contains(&name) && v <= 0.0 {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: v,
                    requirement: "positive",
                });
            }
        }
        let non_negative = ["wheel_diam_inertia", "link1_com", "link2_com"];
        for name in non_negative {
            let v = self.get(name).unwrap_or(f64::NAN);
            if v < 0.0 {
                return Err(Error::InvalidParameter {
                    name: name.into(),
                    value: v,
                    requirement: "non-negative",
                });
            }
        }
        if self.cm_offset + self.lookahead == 0.0 {
            return Err(Error::InvalidParameter {
                name: "lookahead".into(),
                value: self.lookahead,
                requirement: "off the wheel axle (cm_offset + lookahead != 0), or Phi of eq. (17) is singular",
            });
        }
        Ok(())
    }
}
