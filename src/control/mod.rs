//! The controller: capture, track, synchronize (Algorithm 1 of Li et al. 2023).
//!
//! A thin, pure, allocation-free layer: [`Controller::new`] with a
//! [`ControlConfig`], then [`Controller::update`] once per ping (and between
//! pings if wanted) with a [`ControlInput`]; it returns a [`ControlOutput`]
//! with the surge speed, yaw rate, thruster commands, the state and any
//! transition, and the terms behind the command. Units: metres, seconds,
//! radians; positive yaw rate is clockwise seen from above. See
//! `docs/control.md`.

pub mod capture;
pub mod config;
pub mod controller;
pub mod follower;
pub mod mixer;
pub mod pid;
pub mod state;
pub mod target;
pub mod track;

pub use capture::{Sector, Spin, SpinRule, ThetaMaxForm};
pub use config::{
    CaptureConfig, CaptureStrategy, CaptureSurge, ControlConfig, ControlConfigError, LinkConfig,
    PidBase, TrackConfig,
};
pub use controller::Controller;
pub use follower::{
    Follower, FollowerConfig, FollowerConfigError, FollowerInput, FollowerMode, FollowerOutput,
    FollowerTerms, HullModel,
};
pub use mixer::{MixerConfig, ThrusterCommand};
pub use pid::{IncrementalPid, PidGains, PidTerms};
pub use state::{
    ControlInput, ControlOutput, ControlState, ControlTerms, LinkStatus, Measurement, RejectReason,
    RelativeFix, Transition, TransitionReason,
};
pub use target::{FixUse, ManoeuvreModel, TargetEstimate, TargetFilter, TargetFix};
pub use track::HorizontalModel;
