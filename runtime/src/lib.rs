//! Runs the generated filters on sensor data: sensor, truth and estimate files ([`log`],
//! read through the streaming, bounded [`lines`]), the artificial data generator
//! ([`sim`]), every generated filter behind one trait ([`filter`]), the run loop of the
//! report's Figure 6 ([`run`]: fast IMUs with the spec's tuning, [`imu`]; delayed
//! measurements fused at their own time) with its checked config ([`config`]),
//! plausibility bounds ([`plausible`]) and gate lock-out recovery ([`lockout`]),
//! sphere-fit calibration ([`calib`]), PNG figures ([`plot`]), the 3-D attitude replay
//! page ([`view`]) and the report's experiments ([`experiments`]), PX4 flight logs
//! imported ([`ulog`], GPS through [`geodesy`]) and estimates compared with a reference
//! ([`compare`]). Every output is written whole or not at all ([`atomic`]); input echoed
//! in messages is bounded ([`text`]).

pub mod align;
pub mod atomic;
pub mod calib;
pub mod compare;
pub mod config;
pub mod consistency;
pub mod cost;
pub mod experiments;
pub mod filter;
pub mod geodesy;
pub mod imu;
pub mod lines;
pub mod lockout;
pub mod log;
pub mod math;
pub mod observe;
pub mod plausible;
pub mod plot;
pub mod plot_error;
pub mod run;
pub mod score;
pub mod sim;
pub mod spec;
pub mod text;
pub mod ulog;
pub mod view;
