//! Test helpers: the shared references and their readers are testkit's.
#![allow(dead_code, unused_imports)]

pub use testkit::{bench, model, read_bench_csv as read_csv, read_mot, read_trc_mm, shared};
