//! Deployable intention alarms: a decision policy over a vehicle's probabilities
//! ([`policy`]), its scoring against lane changes ([`sweep`]), the anticipation–false-alarm
//! curve and calibration to a target ([`curve`]), and AUC by time to crossing ([`ttc`]).
//! `eval` (every model) and `stream` (the SNN) score through this one code.

pub mod curve;
pub mod policy;
pub mod sweep;
pub mod ttc;

pub use curve::{AtFa, Calibrated, CurvePoint, PolicyScore, Target};
pub use policy::{AlarmPolicy, AlarmState};
pub use sweep::{AlarmParams, AlarmTally, Sweep};
pub use ttc::{TtcAuc, auc_by_ttc};
