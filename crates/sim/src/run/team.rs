//! A team's own section of the summary: what each vehicle and its cable did
//! ([`TeamMetrics`], an observer like the others), the closest two vehicles came and how far the
//! load strayed from its reference. Everything else a team's run reports (the load's path, its
//! swing, clearances, events, release) comes from the observers every run has.

use std::ops::ControlFlow;

use serde::{Deserialize, Serialize};
use slung_control::{Observer, StepRecord};

/// What a team's run did, per vehicle and its cable.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TeamSummary {
    /// Each vehicle, in the team's order.
    pub vehicles: Vec<TeamVehicleSummary>,
    /// Smallest distance between two vehicles' centres, m (none for a team of one).
    pub min_vehicle_distance_m: Option<f64>,
    /// The two vehicles that came closest (none for a team of one).
    pub closest_pair: Option<[String; 2]>,
    /// Largest distance of the load from its reference, m.
    pub peak_load_tracking_error_m: f64,
}

/// One vehicle of a team and its cable over a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TeamVehicleSummary {
    /// The vehicle's name.
    pub name: String,
    /// Largest tilt, degrees.
    pub peak_tilt_deg: f64,
    /// Time with at least one rotor clipped at its limit, s.
    pub rotor_saturation_s: f64,
    /// Smallest tension of its cable, N.
    pub min_tension_n: f64,
    /// Largest tension of its cable, N.
    pub max_tension_n: f64,
    /// Time its cable pulled nothing (an elastic cable slack), s: 0 for a rigid cable.
    #[serde(default)]
    pub slack_s: f64,
}

/// One vehicle's running figures.
#[derive(Debug, Clone)]
struct Vehicle {
    /// Its lowest tilt cosine (R e₃ · e₃): its peak tilt, taken once at the end.
    lowest_tilt_cosine: f64,
    saturated_steps: u64,
    slack_steps: u64,
    min_tension: f64,
    max_tension: f64,
}

/// Observer of a team's own figures (module docs).
#[derive(Debug, Clone)]
pub struct TeamMetrics {
    names: Vec<String>,
    physics_dt: f64,
    vehicles: Vec<Vehicle>,
    peak_error: f64,
}

impl TeamMetrics {
    /// The figures of a team of vehicles `names`, with physics step `physics_dt` (s).
    pub fn new(names: &[String], physics_dt: f64) -> Self {
        let vehicle = Vehicle {
            lowest_tilt_cosine: 1.0,
            saturated_steps: 0,
            slack_steps: 0,
            min_tension: f64::INFINITY,
            max_tension: f64::NEG_INFINITY,
        };
        Self { names: names.to_vec(), physics_dt, vehicles: vec![vehicle; names.len()], peak_error: 0.0 }
    }

    /// The team's section of the summary, with the closest two vehicles (m, their indices) as
    /// the contact stop measured them.
    pub fn summary(&self, closest: Option<(f64, usize, usize)>) -> TeamSummary {
        let dt = self.physics_dt;
        let vehicles = self
            .names
            .iter()
            .zip(&self.vehicles)
            .map(|(name, v)| TeamVehicleSummary {
                name: name.clone(),
                peak_tilt_deg: slung_math::acos(v.lowest_tilt_cosine.clamp(-1.0, 1.0)).to_degrees(),
                rotor_saturation_s: v.saturated_steps as f64 * dt,
                min_tension_n: v.min_tension,
                max_tension_n: v.max_tension,
                slack_s: v.slack_steps as f64 * dt,
            })
            .collect();
        TeamSummary {
            vehicles,
            min_vehicle_distance_m: closest.map(|(d, _, _)| d),
            closest_pair: closest.map(|(_, i, j)| [self.names[i].clone(), self.names[j].clone()]),
            peak_load_tracking_error_m: self.peak_error,
        }
    }
}

impl Observer for TeamMetrics {
    fn observe(&mut self, r: &StepRecord<'_>) -> ControlFlow<String> {
        for (i, v) in self.vehicles.iter_mut().enumerate() {
            v.lowest_tilt_cosine = v.lowest_tilt_cosine.min(r.vehicles[i].tilt_cosine());
            let tension = r.tensions[i];
            v.min_tension = v.min_tension.min(tension);
            v.max_tension = v.max_tension.max(tension);
            v.slack_steps += u64::from(tension <= 0.0);
            v.saturated_steps += u64::from(r.controls[i].saturated);
        }
        self.peak_error = self.peak_error.max((r.load_position - r.reference.position).norm());
        ControlFlow::Continue(())
    }
}
