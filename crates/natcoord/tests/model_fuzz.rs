//! The model loader on random mutations (byte flips, truncations, deletions, insertions,
//! repeated blocks) of the four-DOF model file: `Ok` or `Err`, never a panic. 200 cases,
//! `PROPTEST_CASES=N` to run longer (fuzz/README.md).

use proptest::prelude::*;

use testkit::mutate::{apply, cases, Op};

/// A mutation of this format (its syntax bytes, blocks repeated up to 256 bytes).
fn op() -> impl Strategy<Value = Op> {
    testkit::mutate::op(b"{}[\",-9e0", 256)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: cases(), failure_persistence: None, .. ProptestConfig::default() })]

    #[test]
    fn model_loader_mutations(ops in proptest::collection::vec(op(), 1..6)) {
        let src = testkit::model_json().into_bytes();
        let m = apply(src, &ops);
        let text = String::from_utf8_lossy(&m);
        if let Err(e) = natcoord::Model::from_json_str(&text, "mutated.json") {
            prop_assert!(e.to_string().contains("mutated.json"), "{}", e);
        }
    }
}
