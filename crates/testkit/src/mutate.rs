//! Byte mutations of a file for the fuzz targets (`crates/formats/tests/corpus_fuzz.rs`,
//! `crates/natcoord/tests/model_fuzz.rs`; fuzz/README.md): single bytes set (to a byte of
//! the format's syntax or any), truncations, deletions, insertions and repeated blocks, at
//! positions biased to a file's start (its header).

use proptest::prelude::*;

/// One mutation.
#[derive(Debug, Clone)]
pub enum Op {
    /// The byte at a position set.
    Set(usize, u8),
    /// The file cut at a length.
    Truncate(usize),
    /// `len` bytes from a position removed.
    Delete(usize, usize),
    /// Bytes inserted at a position.
    Insert(usize, Vec<u8>),
    /// The block of `len` bytes at `pos` repeated `times` more times in place.
    Repeat(usize, usize, usize),
}

/// Cases per fuzz target: `PROPTEST_CASES` when set (to run longer), else 200.
pub fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(200)
}

/// A mutation: a byte set to one of `syntax` (the format's delimiters and digits) or any
/// byte, six times as often as each of the others; repeated blocks up to `max_block` bytes.
/// Positions are taken modulo the file's length, half of them within its first 4 KiB.
pub fn op(syntax: &'static [u8], max_block: usize) -> impl Strategy<Value = Op> {
    let byte = prop_oneof![any::<u8>(), proptest::sample::select(syntax)];
    let pos = prop_oneof![0usize..4096, 0usize..usize::MAX];
    prop_oneof![
        6 => (pos.clone(), byte).prop_map(|(p, b)| Op::Set(p, b)),
        1 => (0usize..usize::MAX).prop_map(Op::Truncate),
        1 => (pos.clone(), 1usize..64).prop_map(|(p, n)| Op::Delete(p, n)),
        1 => (pos.clone(), proptest::collection::vec(any::<u8>(), 1..16))
            .prop_map(|(p, v)| Op::Insert(p, v)),
        1 => (pos, 1usize..max_block.max(2), 1usize..4).prop_map(|(p, n, k)| Op::Repeat(p, n, k)),
    ]
}

/// `b` with `ops` applied in order (an empty file is left as it is).
pub fn apply(mut b: Vec<u8>, ops: &[Op]) -> Vec<u8> {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_mutation_does_what_it_says() {
        let b = b"abcdef".to_vec();
        assert_eq!(apply(b.clone(), &[Op::Set(7, b'X')]), b"aXcdef");
        assert_eq!(apply(b.clone(), &[Op::Truncate(10)]), b"abcd");
        assert_eq!(apply(b.clone(), &[Op::Delete(1, 2)]), b"adef");
        assert_eq!(
            apply(b.clone(), &[Op::Insert(2, b"--".to_vec())]),
            b"ab--cdef"
        );
        assert_eq!(apply(b.clone(), &[Op::Repeat(1, 2, 2)]), b"abcbcbcdef");
        assert!(apply(Vec::new(), &[Op::Set(0, 1)]).is_empty());
    }
}
