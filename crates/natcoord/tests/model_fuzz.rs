//! The model loader on random mutations (byte flips, truncations, deletions, insertions,
//! repeated blocks) of the four-DOF model file: `Ok` or `Err`, never a panic. 200 cases,
//! `PROPTEST_CASES=N` to run longer (fuzz/README.md).

use proptest::prelude::*;

/// Cases: `PROPTEST_CASES` when set, else 200.
fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200)
}

#[derive(Debug, Clone)]
enum Op {
    Set(usize, u8),
    Truncate(usize),
    Delete(usize, usize),
    Insert(usize, Vec<u8>),
    Repeat(usize, usize, usize),
}

fn op() -> impl Strategy<Value = Op> {
    let byte = prop_oneof![
        any::<u8>(),
        Just(b'{'),
        Just(b'}'),
        Just(b'['),
        Just(b'"'),
        Just(b','),
        Just(b'-'),
        Just(b'9'),
        Just(b'e'),
        Just(b'0'),
    ];
    prop_oneof![
        6 => (any::<usize>(), byte).prop_map(|(p, b)| Op::Set(p, b)),
        1 => any::<usize>().prop_map(Op::Truncate),
        1 => (any::<usize>(), 1usize..64).prop_map(|(p, n)| Op::Delete(p, n)),
        1 => (any::<usize>(), proptest::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(p, v)| Op::Insert(p, v)),
        1 => (any::<usize>(), 1usize..256, 1usize..4).prop_map(|(p, n, k)| Op::Repeat(p, n, k)),
    ]
}

fn apply(mut b: Vec<u8>, ops: &[Op]) -> Vec<u8> {
    for o in ops {
        if b.is_empty() {
            break;
        }
        let n = b.len();
        match o {
            Op::Set(p, v) => b[p % n] = *v,
            Op::Truncate(l) => b.truncate(l % n),
            Op::Delete(p, k) => {
                let p = p % n;
                b.drain(p..(p + k).min(n));
            }
            Op::Insert(p, v) => {
                let p = p % n;
                b.splice(p..p, v.iter().copied());
            }
            Op::Repeat(p, len, k) => {
                let p = p % n;
                let block = b[p..(p + len).min(n)].to_vec();
                let copies: Vec<u8> = block
                    .iter()
                    .copied()
                    .cycle()
                    .take(block.len() * k)
                    .collect();
                b.splice(p..p, copies);
            }
        }
    }
    b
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
