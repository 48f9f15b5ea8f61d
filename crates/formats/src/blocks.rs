//! Text tables written block by block: waves of row blocks formatted in parallel (rayon)
//! into buffers that are reused from wave to wave, each wave written in order by the calling
//! thread while the pool formats the next. A table of any length then needs a few MB of
//! memory, always the same (a 6001-row kinematics table is 16 MB of text: formatted into
//! fresh memory, its pages cost more kernel time than the formatting itself).

use rayon::prelude::*;
use std::io::Write;
use std::ops::Range;

/// Rows per block.
pub const BLOCK_ROWS: usize = 64;

/// Blocks per wave (enough to keep every core of the machine busy).
fn wave_blocks() -> usize {
    2 * rayon::current_num_threads().max(1)
}

/// Writes rows `0..n_rows` to `w`: `format(rows, buffer)` appends the text of a block of
/// consecutive rows to an empty buffer. Returns the first write error.
pub fn write_blocks<F>(w: &mut (dyn Write + Send), n_rows: usize, format: F) -> std::io::Result<()>
where
    F: Fn(Range<usize>, &mut String) + Sync,
{
    let per_wave = wave_blocks();
    let wave_rows = per_wave * BLOCK_ROWS;
    let fill = |bufs: &mut Vec<String>, start: usize| {
        bufs.par_iter_mut().enumerate().for_each(|(j, b)| {
            b.clear();
            let a = start + j * BLOCK_ROWS;
            if a < n_rows {
                format(a..(a + BLOCK_ROWS).min(n_rows), b);
            }
        });
    };
    // two sets of buffers: one wave is written while the next is formatted
    let mut ready: Vec<String> = vec![String::new(); per_wave];
    let mut next: Vec<String> = vec![String::new(); per_wave];
    fill(&mut ready, 0);
    let mut start = 0;
    while start < n_rows {
        let more = start + wave_rows < n_rows;
        // The next wave is formatted on the pool while this thread writes the last one: a
        // write never occupies a pool thread (called from outside the pool, `rayon::join`
        // would run both halves on pool threads, the write blocking one of them).
        let written = rayon::in_place_scope(|s| {
            if more {
                let next = &mut next;
                let fill = &fill;
                s.spawn(move |_| fill(next, start + wave_rows));
            }
            ready.iter().try_for_each(|b| w.write_all(b.as_bytes()))
        });
        written?;
        std::mem::swap(&mut ready, &mut next);
        start += wave_rows;
    }
    Ok(())
}

/// [`write_blocks`] one row at a time: `row(k, line)` appends the text of row k (line end
/// included) to an empty buffer. Each row is formatted into a small buffer that stays in the
/// core's L1 cache and appended to its block whole: the block's memory, last read by the
/// writing thread, then takes one long copy per row instead of one short copy per value.
pub fn write_row_blocks<F>(w: &mut (dyn Write + Send), n_rows: usize, row: F) -> std::io::Result<()>
where
    F: Fn(usize, &mut String) + Sync,
{
    write_blocks(w, n_rows, |rows, b| {
        let mut line = String::with_capacity(4096);
        for k in rows {
            line.clear();
            row(k, &mut line);
            b.push_str(&line);
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rows_come_out_in_order_whatever_the_blocks_and_waves() {
        for n in [0, 1, 63, 64, 65, 1000, 4097] {
            let mut out = Vec::new();
            write_blocks(&mut out, n, |rows, b| {
                for k in rows {
                    b.push_str(&format!("{k}\n"));
                }
            })
            .expect("written");
            let want: String = (0..n).map(|k| format!("{k}\n")).collect();
            assert_eq!(String::from_utf8(out).expect("utf-8"), want, "{n} rows");
            let mut out = Vec::new();
            write_row_blocks(&mut out, n, |k, line| line.push_str(&format!("{k}\n")))
                .expect("written");
            assert_eq!(
                String::from_utf8(out).expect("utf-8"),
                want,
                "{n} rows, row by row"
            );
        }
    }
}
