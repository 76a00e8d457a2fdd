//! Fixed parameters of the vehicle, the load and the environment (paper Table 1).

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

use crate::DynamicsError;

/// Cable length `l1` of the paper's Table 1 (experiments 1 and 2), m.
pub const CABLE_LENGTH_L1: f64 = 0.873;
/// Cable length `l2` of the paper's Table 1 (experiment 3), m.
pub const CABLE_LENGTH_L2: f64 = 0.505;

/// Table 1 gives C_f and C_t per (motor rpm)²: converting to per (rad/s)².
/// Evidence that Table 1 means rpm: with C_f = 1.1429e-9 N/rpm², the unloaded AR.Drone
/// (0.380 kg) hovers at 28,560 rpm per motor, Parrot's published hover speed (28,500 rpm).
const RPM_SQUARED_PER_RAD_PER_S_SQUARED: f64 =
    (60.0 / (2.0 * std::f64::consts::PI)) * (60.0 / (2.0 * std::f64::consts::PI));

/// Parameters of the quadrotor itself.
///
/// Paper symbols: `mass` = m, `inertia` = J, `arm_length` = k1, `yaw_moment_per_thrust` = k2,
/// `thrust_coefficient` = C_f, `torque_coefficient` = C_t.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParams {
    /// Vehicle mass m, kg.
    pub mass: f64,
    /// Inertia matrix J about the centre of mass, in the body frame, kg·m².
    pub inertia: Matrix3<f64>,
    /// Distance k1 from the centre of mass to each rotor axis, m. The rotors sit on the
    /// diagonals of the X frame, so each rotor's lever about the body x and y axes is
    /// `arm_length / √2` (see `docs/model.md` on eq. 8).
    pub arm_length: f64,
    /// Yaw reaction torque per newton of rotor thrust, k2, m (Table 1 prints N·m·s², a typo).
    pub yaw_moment_per_thrust: f64,
    /// Rotor thrust coefficient C_f in f_i = C_f ω_i², N·s²/rad² (ω in rad/s).
    pub thrust_coefficient: f64,
    /// Rotor reaction-torque coefficient C_t in τ_i = C_t ω_i², N·m·s²/rad². Informational:
    /// the model uses k2 for yaw (C_t/C_f = 0.028 m, 3.5% below Table 1's k2 = 0.029 m).
    pub torque_coefficient: f64,
    /// Largest force one rotor can produce, N.
    pub rotor_force_max: f64,
    /// First-order motor time constant, s; 0 means rotor forces follow commands instantly.
    pub motor_time_constant: f64,
}

/// Parameters of the cable-suspended load.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoadParams {
    /// Load mass m_c, kg (a point mass).
    pub mass: f64,
    /// Cable length l, m (massless, attached at the vehicle's centre of mass).
    pub cable_length: f64,
    /// How the cable behaves: the paper's always-taut rigid cable by default.
    #[serde(default)]
    pub cable: crate::CableModel,
}

/// All fixed parameters of the coupled system.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemParams {
    /// The quadrotor: mass, inertia, rotor geometry and limits (Table 1).
    pub vehicle: VehicleParams,
    /// The load and its cable.
    pub load: LoadParams,
    /// Gravitational acceleration g, m/s², acting along world −z.
    pub gravity: f64,
    /// Aerodynamic drag of vehicle and load (none by default).
    #[serde(default)]
    pub drag: crate::DragParams,
    /// The ground plane z = 0 as a contact for vehicle and load (none by default: the paper's
    /// model flies without one).
    #[serde(default)]
    pub ground: Option<crate::GroundParams>,
}

impl VehicleParams {
    /// The Parrot AR.Drone 2.0 of the paper's Table 1.
    ///
    /// Table 1 gives no rotor limit. We take 41,000 motor rpm (the AR.Drone motors' reported
    /// top speed; an engineering value, not from the paper), i.e. 1.92 N per rotor: a
    /// thrust-to-weight ratio of 2.06 unloaded and 1.82 with the 50 g load.
    pub fn ardrone() -> Self {
        let c_f_rpm = 1.1429e-9;
        let max_rpm: f64 = 41_000.0;
        Self {
            mass: 0.380,
            inertia: Matrix3::from_diagonal(&nalgebra::Vector3::new(9.57e-3, 18.57e-3, 25.55e-3)),
            arm_length: 0.1782,
            yaw_moment_per_thrust: 0.0290,
            thrust_coefficient: c_f_rpm * RPM_SQUARED_PER_RAD_PER_S_SQUARED,
            torque_coefficient: 3.2e-11 * RPM_SQUARED_PER_RAD_PER_S_SQUARED,
            rotor_force_max: c_f_rpm * max_rpm * max_rpm,
            motor_time_constant: 0.0,
        }
    }

    /// A Bitcraze Crazyflie 2.x with a motion-capture deck, the vehicle of the cable-transport
    /// benchmarks flown with small teams (coltrans-planning's among them).
    ///
    /// Mass 34 g; J and the 46 mm arm (half the 92 mm motor-to-motor diagonal) from Förster's
    /// system identification ("System identification of the Crazyflie 2.0 nano quadrocopter",
    /// ETH Zürich, 2015), with the products of inertia left out; k2 = 0.006 m, its measured
    /// torque per thrust. C_f = 2.3·10⁻⁸ N·s²/rad² (14.5 g of thrust at 2,500 rad/s, Bitcraze's
    /// thrust stand), and 0.15 N per rotor at most (about 15 g, what the stand reaches at full
    /// charge): a thrust-to-weight ratio of 1.8 unloaded. The torque coefficient is C_f k2.
    pub fn crazyflie2() -> Self {
        let c_f = 2.3e-8;
        Self {
            mass: 0.034,
            inertia: Matrix3::from_diagonal(&nalgebra::Vector3::new(16.6e-6, 16.6e-6, 29.3e-6)),
            arm_length: 0.046,
            yaw_moment_per_thrust: 0.006,
            thrust_coefficient: c_f,
            torque_coefficient: c_f * 0.006,
            rotor_force_max: 0.15,
            motor_time_constant: 0.0,
        }
    }

    /// Rotor speed (rad/s) that produces `force` (N): ω = √(f / C_f).
    pub fn rotor_speed_for_force(&self, force: f64) -> f64 {
        (force.max(0.0) / self.thrust_coefficient).sqrt()
    }
}

impl SystemParams {
    /// The paper's system: AR.Drone 2.0, a 50 g load, the given cable length, g = 9.81 m/s².
    /// Use [`CABLE_LENGTH_L1`] or [`CABLE_LENGTH_L2`] for the paper's two cables.
    pub fn ardrone_paper(cable_length: f64) -> Self {
        Self {
            vehicle: VehicleParams::ardrone(),
            load: LoadParams { mass: 0.050, cable_length, cable: crate::CableModel::Rigid },
            gravity: 9.81,
            drag: crate::DragParams::default(),
            ground: None,
        }
    }

    /// Vehicle plus load mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.vehicle.mass + self.load.mass
    }

    /// Angular frequency of small load swings, rad/s, with the vehicle level and its thrust
    /// holding the total weight: ω² = g (m + m_c) / (m l). The vehicle recoils against the
    /// swing, so this is faster than the fixed-pivot pendulum √(g/l).
    pub fn swing_angular_frequency(&self) -> f64 {
        let m = self.vehicle.mass;
        let m_c = self.load.mass;
        (self.gravity * (m + m_c) / (m * self.load.cable_length)).sqrt()
    }

    /// Checks every parameter for its physical range.
    pub fn validate(&self) -> Result<(), DynamicsError> {
        let positive = |name, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(DynamicsError::InvalidParameter { name, value, reason: "must be finite and > 0" })
            }
        };
        let v = &self.vehicle;
        positive("vehicle.mass", v.mass)?;
        positive("vehicle.arm_length", v.arm_length)?;
        positive("vehicle.yaw_moment_per_thrust", v.yaw_moment_per_thrust)?;
        positive("vehicle.thrust_coefficient", v.thrust_coefficient)?;
        positive("vehicle.torque_coefficient", v.torque_coefficient)?;
        positive("vehicle.rotor_force_max", v.rotor_force_max)?;
        positive("load.mass", self.load.mass)?;
        positive("load.cable_length", self.load.cable_length)?;
        positive("gravity", self.gravity)?;
        let d = &self.drag;
        for (name, value) in [
            ("vehicle.drag_area", d.vehicle_drag_area),
            ("load.drag_area", d.load_drag_area),
            ("environment.air_density", d.air_density),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                return Err(DynamicsError::InvalidParameter { name, value, reason: "must be finite and >= 0" });
            }
        }
        self.load.cable.validate()?;
        if !(v.motor_time_constant.is_finite() && v.motor_time_constant >= 0.0) {
            return Err(DynamicsError::InvalidParameter {
                name: "vehicle.motor_time_constant",
                value: v.motor_time_constant,
                reason: "must be finite and >= 0",
            });
        }
        let j = &v.inertia;
        for value in j.iter() {
            if !value.is_finite() {
                return Err(DynamicsError::InvalidParameter {
                    name: "vehicle.inertia",
                    value: *value,
                    reason: "entries must be finite",
                });
            }
        }
        let symmetric = (j - j.transpose()).abs().max() <= 1e-12 * j.abs().max();
        let eigen = j.symmetric_eigenvalues();
        let min_eigen = eigen.min();
        if !symmetric || min_eigen <= 0.0 {
            return Err(DynamicsError::InvalidParameter {
                name: "vehicle.inertia",
                value: min_eigen,
                reason: "must be symmetric positive definite (value: smallest eigenvalue)",
            });
        }
        // Triangle inequality of principal moments: any real rigid body satisfies it.
        let (a, b, c) = (eigen[0], eigen[1], eigen[2]);
        if a + b < c * (1.0 - 1e-9) || a + c < b * (1.0 - 1e-9) || b + c < a * (1.0 - 1e-9) {
            return Err(DynamicsError::InvalidParameter {
                name: "vehicle.inertia",
                value: c.max(a).max(b),
                reason: "principal moments violate the triangle inequality (no real body has them)",
            });
        }
        let hover_per_rotor = self.total_mass() * self.gravity / 4.0;
        if v.rotor_force_max <= hover_per_rotor {
            return Err(DynamicsError::InvalidParameter {
                name: "vehicle.rotor_force_max",
                value: v.rotor_force_max,
                reason: "must exceed a quarter of the total weight, or the vehicle cannot hover",
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn table_1_constants_mean_motor_rpm() {
        let v = VehicleParams::ardrone();
        let hover_rpm = v.rotor_speed_for_force(v.mass * 9.81 / 4.0) * 60.0 / (2.0 * std::f64::consts::PI);
        // Parrot's published hover speed of the AR.Drone 2.0 is 28,500 rpm.
        assert_relative_eq!(hover_rpm, 28_500.0, max_relative = 0.01);
    }

    /// The Crazyflie preset: 14.5 g of thrust at 2,500 rad/s (its C_f's source), a
    /// thrust-to-weight ratio of 1.8, and it hovers carrying a third of 10 g but not 50 g alone.
    #[test]
    fn crazyflie_preset_meets_its_sources() {
        let v = VehicleParams::crazyflie2();
        assert_relative_eq!(v.thrust_coefficient * 2_500f64.powi(2) / 9.81, 0.0145, max_relative = 0.02);
        assert_relative_eq!(4.0 * v.rotor_force_max / (v.mass * 9.81), 1.8, max_relative = 0.01);
        let mut p = SystemParams { vehicle: v, ..SystemParams::ardrone_paper(0.5) };
        p.load.mass = 0.01 / 3.0;
        p.validate().unwrap();
        p.load.mass = 0.05;
        assert!(matches!(p.validate(), Err(DynamicsError::InvalidParameter { name: "vehicle.rotor_force_max", .. })));
    }

    #[test]
    fn paper_preset_is_valid_and_fails_on_bad_values() {
        let p = SystemParams::ardrone_paper(CABLE_LENGTH_L1);
        p.validate().unwrap();
        let mut bad = p.clone();
        bad.load.cable_length = -0.1;
        assert!(matches!(bad.validate(), Err(DynamicsError::InvalidParameter { name: "load.cable_length", .. })));
        let mut bad = p.clone();
        bad.vehicle.inertia[(0, 0)] = f64::NAN;
        assert!(bad.validate().is_err());
        let mut bad = p;
        bad.vehicle.rotor_force_max = 0.5;
        assert!(bad.validate().is_err());
    }
}
