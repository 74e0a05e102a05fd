//! # tp2p-host
//!
//! Host-side tools of TP2P: preference datasets in, a Bradley–Terry ranking and `sigma_max` out,
//! compiled to the task file that [`tp2p_monitor`] loads.

pub use tp2p_monitor as monitor;

pub mod bt;
pub mod cli;
pub mod demo;
pub mod error;
pub mod export;
pub mod infer;
pub mod ipc_cmd;
pub mod learn_cmd;
pub mod pipeline;
pub mod plan;
pub mod prefs;
pub mod warehouse;
