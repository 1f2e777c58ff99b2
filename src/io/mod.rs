//! Everything that crosses the process boundary: config files and `--set`, the outputs (CSV,
//! JSON summary, SVG plot, dense samples, compare reports, the Crazyflie export) written atomically, the references
//! read by `--compare`, paths and their identity, and the OS calls behind them (`os`).

pub mod body;
pub mod compare;
pub mod config;
pub mod crazyflie;
pub mod dense;
pub mod json;
pub mod map;
pub mod os;
pub mod output;
pub mod overrides;
pub mod paths;
pub mod piece_timing;
pub mod plot;
pub mod start_wire;
pub mod summary;
pub mod sweep;
