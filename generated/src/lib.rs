//! The filters generated from the specs in `estimator-spec/specs/`, one module per spec.
//! `no_std`, no allocation, no panicking paths.
#![no_std]
