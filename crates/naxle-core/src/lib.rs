//! naxle-core: dynamics of a skid-steered mobile robot with N parallel axles.
//!
//! The physics contract is `MODEL.md` v2 (shared with the project): `N` axles, `2N` driven wheels
//! with longitudinal and lateral slip at a contact point under each wheel, a two-stage suspension
//! per wheel over a terrain, flexible-joint motors, and the reduced Euler–Lagrange equations on
//! the null space of the nonholonomic constraints. A [`World`] (surface + terrain) travels beside
//! the [`Model`] into every state function and the simulation.
//!
//! ```
//! use naxle_core::{Model, Data, Surface, Terrain, TerrainConfig, World, forward_dynamics, equilibrium};
//! let model = Model::preset("paper").unwrap();
//! let bump = TerrainConfig::Ridge { position: 0.5, width: 0.3, height: 0.03, direction_deg: 0.0 };
//! let world = World::new(Surface::preset("loose_gravel").unwrap(), Terrain::new(&[bump], None).unwrap());
//! let mut data = Data::new(&model);
//! let q = equilibrium(&model, &world.terrain, 0.0, 0.0, 0.0).unwrap();
//! let v = vec![0.0; model.nv];
//! let tau = vec![1.0; model.n_wheels];
//! let vdot = forward_dynamics(&model, &mut data, &q, &v, &tau, &world).unwrap();
//! assert_eq!(vdot.len(), model.nv);
//! ```
#![warn(missing_docs)]

/// The README's Rust example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
pub struct ReadmeDoctests;

// The public API: the schema (`config`), the driver and its observers (`simulate`), terrain
// and world (`terrain`), the generic integrators (`integrate`), the dense reference
// formulation (`dense`), sweeps (`sweep`), and the items re-exported below. The other modules
// are implementation; what users need of them is re-exported at the root
// (docs/architecture.md lists where each concept lives).
pub mod config;
pub mod dense;
mod dual;
mod dynamics;
mod energy;
mod equilibrium;
mod error;
pub mod integrate;
mod jacobian;
mod kinematics;
mod linearize;
mod model;
mod outputs;
pub mod patches;
pub mod sensors;
pub mod simulate;
/// The scenario: the schema of a scenario file and the runnable scenario built from it (lives in
/// [`config::scenario`]).
pub use config::scenario;
pub mod sweep;
pub mod terrain;
mod traction;

pub use config::{RobotConfig, SurfaceConfig, SurfaceTable, SuspensionKind, TractionPoint};
pub use config::{SolverOption, SOLVER_OPTIONS};
pub use dynamics::{forward_dynamics, velocity, wheel_state, Data};
pub use energy::{
    dissipation_full, energy, kinetic_energy_full, potential_energy, power, Energy, Power,
};
pub use equilibrium::equilibrium;
pub use error::{NaxleError, Result};
pub use jacobian::{jacobians, jacobians_into, JacobianWork, Jacobians};
pub use linearize::{linearize, rk4_stability_limit, rk4_warning, Linearization, StabilityLimit};
pub use model::{DcMotor, Model, MotorLimits, QLayout, VLayout, WheelParams};
pub use outputs::{Quantity, WheelOutputs, WHEEL_QUANTITY_COUNT};
pub use patches::{PatchConfig, RegionConfig, SurfacePatches};
pub use scenario::{RobotSpec, Scenario, ScenarioConfig, ScenarioInput, SCENARIO_PRESETS};
pub use sensors::{
    Channel, ChannelWidth, EncodersConfig, GnssConfig, ImuConfig, MotorTorqueConfig,
    OdometryConfig, SensorConfig, SensorKind, SensorLog, SensorSuite, MAX_SENSORS,
};
pub use simulate::{
    replay, run, simulate, simulate_with_sensors, Controller, Figures, Method, RunSummary, Sample,
    SampleObserver, Sim, SimBatch, SimEnergy, SimOptions, SimOutput, SolverSettings, StopFlag,
    TorqueConfig, TorqueInput, TorqueSchedule, Trajectory,
};
pub use simulate::{
    Drive, DriveConfig, DriveController, SetpointSchedule, TwistConfig, TwistController,
    WheelSpeedPi, WheelSpeedPiConfig,
};
pub use terrain::{Terrain, TerrainConfig, World};
pub use traction::{
    Contact, DugoffParams, LinearParams, MagicFormulaParams, Surface, TableParams, TractionModel,
};
