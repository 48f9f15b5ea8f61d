//! Criterion benchmarks of kinecon live in `benches/benches/*.rs`; run them with
//! `cargo bench -p kinecon-benches`. Figures and the commands that produced them are in
//! `docs/PERFORMANCE.md`.
