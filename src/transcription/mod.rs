//! Transcriptions of the problem into an NLP for the solver: the `Nlp` trait (in `nlp`) and its
//! two implementations, multiple shooting (`nlp::MultipleShooting`) and single shooting.

pub mod nlp;
pub mod single_shooting;
