//! sanso (三相): SPH for soil, water and air together, on WebGPU and on the CPU.
//!
//! The map is `DESIGN.md`-style: [`case`] reads scenes, [`model`] turns them into constants,
//! [`effects`] decides the passes, [`cpu`] and [`gpu`] are the two engines behind
//! [`engine::Engine`], [`sim`] drives them, [`output`] writes frames.

// Numerical loops over components and particles read best with their indices.
#![allow(clippy::needless_range_loop)]

pub mod bench;
pub mod cancel;
pub mod case;
pub mod check;
pub mod cpu;
pub mod derived;
pub mod effects;
pub mod engine;
pub mod fos;
pub mod frames;
pub mod gpu;
pub mod kernel;
pub mod limit_equilibrium;
pub mod model;
pub mod output;
pub mod physics;
pub mod reservoir;
pub mod roofline;
pub mod seepage;
pub mod sim;
pub mod stages;
pub mod study;
pub mod vent;
pub mod wetting;
