//! What followed each fault of a run ([`FaultMetrics`]): when it struck and was noticed, and
//! from then on the load's largest distance from its reference, the struck vehicle's peak tilt
//! and spin rate, and when the vehicle and the load came down to the ground.

use std::ops::ControlFlow;

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use slung_control::{FaultKind, InjectedFault, Observer, StepRecord};

/// One fault of a run and what followed it. Times in s from the start of the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultSummary {
    /// `rotor`, `cable_snap`, `vehicle_stop` or `gust`.
    pub kind: String,
    /// The struck vehicle's name in a team (its index as a string if unnamed; none for one
    /// vehicle or a gust).
    pub vehicle: Option<String>,
    /// The failed rotor, 0–3 (rotor faults).
    pub rotor: Option<usize>,
    /// When it struck (none: the run ended first, or its place was never reached).
    pub struck_s: Option<f64>,
    /// Whether the controller was told.
    pub told: bool,
    /// When the controller learnt of it: at the strike when told; an untold fault when the
    /// controller's detector noticed its vehicle lost (docs/control.md, "Noticing a fault"),
    /// none if it never did.
    pub noticed_s: Option<f64>,
    /// What an untold fault was noticed as (`cable_snap` or `vehicle_stop`: a failed rotor is
    /// noticed if its vehicle falls).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noticed_as: Option<String>,
    /// The load's largest distance from where its reference puts it after the strike, m (a
    /// team's reference is the load's; one vehicle's is the vehicle's, the load a cable's
    /// length below it).
    pub load_max_excursion_m: Option<f64>,
    /// The struck vehicle's largest tilt after the strike, degrees.
    pub vehicle_peak_tilt_deg: Option<f64>,
    /// The struck vehicle's largest body yaw rate |Ω_z| after the strike, rad/s (a vehicle
    /// that gives up yaw spins).
    pub vehicle_peak_spin_rate: Option<f64>,
    /// When the struck vehicle's sphere first came down to the ground after the strike.
    pub vehicle_down_s: Option<f64>,
    /// When the load's sphere first came down to the ground after the strike.
    pub load_down_s: Option<f64>,
}

/// A fault kind's name in a summary and the scenario file.
fn kind_name(kind: &FaultKind) -> &'static str {
    match kind {
        FaultKind::Rotor { .. } => "rotor",
        FaultKind::CableSnap { .. } => "cable_snap",
        FaultKind::VehicleStop { .. } => "vehicle_stop",
        FaultKind::Gust { .. } => "gust",
    }
}

/// Observer that follows each fault of a run for its summary.
#[derive(Debug, Clone)]
pub struct FaultMetrics {
    faults: Vec<(InjectedFault, FaultSummary)>,
    /// Per fault, the lowest cosine of the struck vehicle's tilt since the strike.
    lowest_tilt_cosine: Vec<Option<f64>>,
    vehicle_radius: f64,
    load_radius: f64,
    /// Where the load is meant to be from the reference, m (world).
    load_from_reference: Vector3<f64>,
}

impl FaultMetrics {
    /// The metrics of `faults` for a run whose vehicles are `names` (none for one vehicle, its
    /// load on a cable of `cable_length` m), with bodies of `vehicle_radius` and `load_radius`
    /// (m).
    pub fn new(
        faults: &[InjectedFault],
        names: &[String],
        cable_length: f64,
        (vehicle_radius, load_radius): (f64, f64),
    ) -> Self {
        let faults = faults
            .iter()
            .map(|f| {
                let kind = kind_name(&f.kind);
                let rotor = match f.kind {
                    FaultKind::Rotor { rotor, .. } => Some(rotor),
                    _ => None,
                };
                let vehicle = f
                    .kind
                    .vehicle()
                    .filter(|_| !names.is_empty())
                    .map(|i| names.get(i).cloned().unwrap_or(i.to_string()));
                let summary = FaultSummary {
                    kind: kind.into(),
                    vehicle,
                    rotor,
                    struck_s: None,
                    told: f.told,
                    noticed_s: None,
                    noticed_as: None,
                    load_max_excursion_m: None,
                    vehicle_peak_tilt_deg: None,
                    vehicle_peak_spin_rate: None,
                    vehicle_down_s: None,
                    load_down_s: None,
                };
                (*f, summary)
            })
            .collect::<Vec<_>>();
        let lowest_tilt_cosine = vec![None; faults.len()];
        let below = if names.is_empty() { cable_length } else { 0.0 };
        Self { faults, lowest_tilt_cosine, vehicle_radius, load_radius, load_from_reference: -below * Vector3::z() }
    }

    /// The summary's faults section.
    pub fn summary(&self) -> Vec<FaultSummary> {
        // The peak tilt from the lowest cosine of the struck vehicle's tilt, at the end only.
        let peak_tilt = |((_, summary), lowest): (&(InjectedFault, FaultSummary), &Option<f64>)| FaultSummary {
            vehicle_peak_tilt_deg: lowest.map(|c| slung_math::acos(c.clamp(-1.0, 1.0)).to_degrees()),
            ..summary.clone()
        };
        self.faults.iter().zip(&self.lowest_tilt_cosine).map(peak_tilt).collect()
    }
}

impl Observer for FaultMetrics {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        for struck in r.faults_struck {
            let summary = &mut self.faults[struck.index].1;
            summary.struck_s = Some(r.time);
            summary.noticed_s = struck.fault.told.then_some(r.time);
        }
        for noticed in r.faults_noticed {
            // The earliest untold fault of the vehicle, struck and not yet noticed.
            let of_it = |(f, s): &&mut (InjectedFault, FaultSummary)| {
                !f.told && s.struck_s.is_some() && s.noticed_s.is_none() && f.kind.vehicle() == noticed.vehicle()
            };
            if let Some((_, summary)) = self.faults.iter_mut().find(of_it) {
                summary.noticed_s = Some(r.time);
                summary.noticed_as = Some(kind_name(noticed).into());
            }
        }
        let excursion = (r.load_position - r.reference.position - self.load_from_reference).norm();
        let load_down = r.load_position.z <= self.load_radius;
        for ((fault, summary), lowest) in self.faults.iter_mut().zip(&mut self.lowest_tilt_cosine) {
            if summary.struck_s.is_none() {
                continue;
            }
            summary.load_max_excursion_m = Some(summary.load_max_excursion_m.unwrap_or(0.0).max(excursion));
            if load_down {
                summary.load_down_s.get_or_insert(r.time);
            }
            let Some(vehicle) = fault.kind.vehicle().and_then(|i| r.vehicles.get(i)) else {
                continue;
            };
            *lowest = Some(lowest.unwrap_or(1.0).min(vehicle.tilt_cosine()));
            let spin = vehicle.angular_velocity_body.z.abs();
            summary.vehicle_peak_spin_rate = Some(summary.vehicle_peak_spin_rate.unwrap_or(0.0).max(spin));
            if vehicle.position.z <= self.vehicle_radius {
                summary.vehicle_down_s.get_or_insert(r.time);
            }
        }
        ControlFlow::Continue(())
    }
}
