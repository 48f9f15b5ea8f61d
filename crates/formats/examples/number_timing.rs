//! Time of the text writers' number formatting (docs/PERFORMANCE.md): 1,000,000 values with
//! full mantissas, like the kinematics tables, as shortest round-trip decimals.
//!
//!     cargo run --release -p formats --example number_timing
fn main() {
    let values: Vec<f64> = (0..1_000_000)
        .map(|k| {
            let t = k as f64 * 0.001;
            (t * 1.3).sin() * 10f64.powi(k % 5 - 2)
        })
        .collect();
    variants(&values);
    variants(&values);
    let mut best = f64::INFINITY;
    let mut bytes = 0;
    for _ in 0..5 {
        let t0 = std::time::Instant::now();
        let mut s = String::with_capacity(values.len() * 25);
        for (i, v) in values.iter().enumerate() {
            if i % 145 != 0 {
                s.push(',');
            }
            formats::number::push_number(&mut s, *v);
        }
        best = best.min(t0.elapsed().as_secs_f64());
        bytes = s.len();
    }
    println!(
        "{} values, {:.1} MB: {:.1} ns a value ({:.1} ms)",
        values.len(),
        bytes as f64 / 1e6,
        best * 1e9 / values.len() as f64,
        best * 1e3
    );
}

#[allow(dead_code)]
fn variants(values: &[f64]) {
    let t0 = std::time::Instant::now();
    let mut s = String::with_capacity(values.len() * 25);
    let mut b = zmij::Buffer::new();
    for v in values {
        s.push_str(b.format_finite(*v));
        s.push(',');
    }
    println!(
        "zmij + push_str: {:.1} ns",
        t0.elapsed().as_secs_f64() * 1e9 / values.len() as f64
    );
    // row buffer: numbers copied byte by byte into a stack row, one push_str per row
    let t0 = std::time::Instant::now();
    let mut s = String::with_capacity(values.len() * 25);
    for row in values.chunks(145) {
        let mut local = [0u8; 145 * 26];
        let mut len = 0;
        for v in row {
            let t = b.format_finite(*v).as_bytes();
            for (d, c) in local[len..len + t.len()].iter_mut().zip(t) {
                *d = *c;
            }
            len += t.len();
            local[len] = b',';
            len += 1;
        }
        s.push_str(std::str::from_utf8(&local[..len]).unwrap_or(""));
    }
    println!(
        "zmij + row buffer: {:.1} ns",
        t0.elapsed().as_secs_f64() * 1e9 / values.len() as f64
    );
    let t0 = std::time::Instant::now();
    let mut n = 0usize;
    for v in values {
        n += b.format_finite(*v).len();
    }
    println!(
        "zmij only: {:.1} ns ({n})",
        t0.elapsed().as_secs_f64() * 1e9 / values.len() as f64
    );
    let t0 = std::time::Instant::now();
    let mut s = String::with_capacity(values.len() * 25);
    let mut r = ryu::Buffer::new();
    for v in values {
        s.push_str(r.format_finite(*v));
        s.push(',');
    }
    println!(
        "ryu + push_str: {:.1} ns",
        t0.elapsed().as_secs_f64() * 1e9 / values.len() as f64
    );
}
