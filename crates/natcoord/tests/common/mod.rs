//! Test helpers: the shared references and their readers are testkit's. (invdyn's unit
//! tests include this file by path until they use testkit themselves.)
#![allow(dead_code, unused_imports)]

pub use testkit::{
    bench, model, model_json, read_csv, read_trc_mm, shared, truth_natural, uniform, TruthFrame,
};
