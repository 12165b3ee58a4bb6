//! The front ends of turboray: the command line's subcommands, the terminal render studio,
//! the benchmarks and the `trace` timing harness. The `turboray` binary is `main.rs`.

#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod bench;
pub mod commands;
mod failure;
pub mod figures;
pub mod game;
pub mod stats;
pub mod studio;
pub mod trace;
mod tui;

pub use failure::Failure;
