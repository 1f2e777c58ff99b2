//! `plan sweep`'s files: the spec and its points (`spec`), one point's result as a results.csv
//! row and a journal record (`record`), and the append-only journal that makes a sweep
//! resumable (`journal`).

pub mod journal;
pub mod record;
pub mod spec;
