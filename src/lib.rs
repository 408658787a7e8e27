//! depthgrid: distances from robot control points to obstacles seen by several depth cameras.
//!
//! An implementation of F. Flacco and A. De Luca, "Real-Time Computation of Distance to Dynamic
//! Obstacles With Multiple Depth Sensors", IEEE RA-L 1(1), 2016, with the corrections a safety
//! monitor needs (see the README's table of deviations).
//!
//! Data flows one way: [`rig`] → [`grid`] → [`map`] → [`frame`] → [`query`] → [`query::PointResult`].

#![allow(clippy::neg_cmp_op_on_partial_ord, reason = "`!(a < b)` is how a NaN is turned away")]
// No unsafe code but the one SSE2 pixel loop of the robot body (`robot::body::scan`), allowed there.
#![deny(unsafe_code)]

pub mod avoidance;
pub mod camera;
pub mod distortion;
pub mod engine;
pub mod error;
pub mod frame;
pub mod gpu;
pub mod grid;
pub mod map;
pub mod monitor;
pub mod points;
pub mod query;
pub mod remap;
pub mod rig;
pub mod robot;

#[cfg(feature = "bench")]
pub mod baseline;
#[cfg(feature = "bench")]
pub mod bench;
#[cfg(feature = "calibration")]
pub mod calibration;
#[cfg(feature = "scene")]
pub mod scene;

pub use engine::{Backend, Engine};
pub use error::{Error, Result};

/// The README's examples, compiled and run as doc tests.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
