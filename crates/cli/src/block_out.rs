//! The per-frame tables of `kinecon process` written as the pipeline hands over its blocks of
//! frames (`pipeline::process_streamed`): `kinematics.csv`, `joint_loads.csv`, their
//! `filtered_only/` twins and `markers_corrected.trc`, each appended block by block into a
//! temporary file of the output set and put in place whole at the end
//! ([`formats::AtomicFile`]).
//!
//! What stays in memory after a block is written ([`Keep`]): the whole trial's results when
//! the run needs them at the end — a trial processed whole (one block), `--truth` (the
//! comparison), a model with anatomical frames (angles, moments, powers and gait cycles are
//! whole-trial analyses) — and otherwise only the per-frame record (statuses, iterations,
//! residuals) and the first block, from which the plots are drawn: a long trial's memory then
//! does not grow with its outputs (docs/PERFORMANCE.md, "Long trials").

use crate::io::{kinematics_row, loads_row, TableFile};
use anyhow::Context;
use invdyn::TrialDynamics;
use natcoord::Model;
use pipeline::{Block, BlockSink, Collector, Kinematics, Outcome, Streamed};
use std::path::{Path, PathBuf};

/// The four tables and the TRC of one run, open in the output folder.
pub struct BlockOutputs {
    corrected: [TableFile; 2],
    baseline: [TableFile; 2],
    trc: formats::trc::TrcWriter,
    /// Load columns of joint_loads.csv (its header without `time`).
    loads_width: usize,
    /// The marker file's rate, first frame and units (for `markers_corrected.trc`).
    trc_meta: (f64, usize, formats::Units),
    /// Memory reused for each block's corrected markers.
    spare: Vec<[f64; 3]>,
    files: Vec<PathBuf>,
    residual: ResidualSum,
    kept: Kept,
    /// Seconds spent writing.
    seconds: f64,
}

/// What a run asks to keep of its blocks (module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Keep {
    /// Every block's results.
    Whole,
    /// The per-frame record, and the first block when `first_block` (for the plots).
    Record {
        /// Keep the first block.
        first_block: bool,
    },
}

/// What a run keeps of its blocks (module docs).
enum Kept {
    /// Every block, joined.
    Whole(Box<Collector>),
    /// The per-frame record and the first block.
    Record(Box<Record>),
}

/// The per-frame record of a trial whose tables were written block by block — its blocks
/// collected without kinematics and with the loads' statuses and residuals only — and its
/// first block whole (for the plots).
struct Record {
    all: Collector,
    /// Keep the first block.
    keep_first: bool,
    first: Option<Collector>,
}

/// Σ|F|² and the count over the frames of every free joint's residual force (the pelvis
/// residual of a gait model).
#[derive(Default)]
struct ResidualSum {
    sum: f64,
    count: usize,
}

impl ResidualSum {
    fn add(&mut self, model: &Model, loads: &TrialDynamics) {
        let free: Vec<usize> = (0..model.joints().len())
            .filter(|&j| model.joints()[j].kind == natcoord::JointKind::Free)
            .collect();
        for f in loads.iter() {
            for &j in &free {
                let v = f.joints[j].force;
                let m2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
                if m2.is_finite() {
                    self.sum += m2;
                    self.count += 1;
                }
            }
        }
    }

    fn rms(&self) -> Option<f64> {
        (self.count > 0).then(|| (self.sum / self.count as f64).sqrt())
    }
}

/// What the blocks gave once the files are in place.
pub struct Finished {
    /// The files written (paths in the staging folder).
    pub files: Vec<PathBuf>,
    /// The trial's outcome: whole, or the per-frame record without kinematics and loads
    /// (`outcome.corrected` and `outcome.baseline` empty, `loads` without joint loads).
    pub outcome: Outcome,
    /// Whether `outcome` holds the whole trial's kinematics and loads.
    pub whole: bool,
    /// The outcome the plots are drawn from: `outcome` when whole, else the first block's.
    pub plotted: Option<Outcome>,
    /// RMS over the frames of the free joints' residual force, N (`None`: no free joint).
    pub free_residual_rms: Option<f64>,
    /// Seconds spent writing the tables.
    pub seconds: f64,
}

impl BlockOutputs {
    /// Opens the tables in `dir` (and `dir/filtered_only`, created), refusing any that would
    /// replace one of `inputs`. `keep`: what to keep of the blocks (module docs).
    pub fn create(
        model: &Model,
        trial: &formats::MarkerTrial,
        frames: usize,
        dir: &Path,
        inputs: &[&Path],
        keep: Keep,
    ) -> anyhow::Result<BlockOutputs> {
        let fo = dir.join("filtered_only");
        for d in [dir, &fo] {
            std::fs::create_dir_all(d)
                .with_context(|| format!("cannot create the output directory {}", d.display()))?;
        }
        let kin_header = natcoord::natural_csv_header(model);
        let loads_header = invdyn::loads_header(model);
        let pair = |d: &Path| -> anyhow::Result<[TableFile; 2]> {
            Ok([
                TableFile::create(&d.join("kinematics.csv"), &kin_header, inputs)?,
                TableFile::create(&d.join("joint_loads.csv"), &loads_header, inputs)?,
            ])
        };
        let trc_path = dir.join("markers_corrected.trc");
        let head = formats::MarkerTrial {
            rate_hz: trial.rate_hz,
            units: trial.units,
            labels: model.markers().iter().map(|m| m.name.clone()).collect(),
            first_frame: trial.first_frame,
            n_frames: frames,
            positions: Vec::new(),
        };
        let trc =
            formats::trc::TrcWriter::create(&trc_path, &head, inputs).map_err(crate::io::flat)?;
        let files = vec![
            trc_path,
            dir.join("kinematics.csv"),
            dir.join("joint_loads.csv"),
            fo.join("kinematics.csv"),
            fo.join("joint_loads.csv"),
        ];
        Ok(BlockOutputs {
            corrected: pair(dir)?,
            baseline: pair(&fo)?,
            trc,
            loads_width: loads_header.len() - 1,
            trc_meta: (trial.rate_hz, trial.first_frame, trial.units),
            spare: Vec::new(),
            files,
            residual: ResidualSum::default(),
            kept: match keep {
                Keep::Whole => Kept::Whole(Box::default()),
                Keep::Record { first_block } => Kept::Record(Box::new(Record {
                    all: Collector::with_capacity(frames),
                    keep_first: first_block,
                    first: None,
                })),
            },
            seconds: 0.0,
        })
    }

    /// The block's rows appended to every file: one thread per file, each formatting on the
    /// rayon pool (as the whole-trial writers do).
    fn write(&mut self, b: &Block<'_>) -> anyhow::Result<()> {
        let model = b.model;
        let n = model.n_coords();
        let width = self.loads_width;
        let (rate, first, units) = self.trc_meta;
        let spare = std::mem::take(&mut self.spare);
        let markers =
            pipeline::markers_of(model, &b.corrected.q, (rate, first + b.start, units), spare);
        let (time, trc) = (b.time, &mut self.trc);
        let [ck, cl] = &mut self.corrected;
        let [bk, bl] = &mut self.baseline;
        let kin = |f: &mut TableFile, k: &Kinematics| {
            f.append(time.len(), |r, row| kinematics_row(time, k, n, r, row))
        };
        let loads = |f: &mut TableFile, d: &TrialDynamics| {
            f.append(time.len().min(d.len()), |r, row| {
                loads_row(model, time, d, width, r, row)
            })
        };
        let (kin, loads) = (&kin, &loads);
        let results: [anyhow::Result<()>; 5] = std::thread::scope(|sc| {
            let h = [
                sc.spawn(|| kin(ck, &b.corrected)),
                sc.spawn(|| loads(cl, &b.loads)),
                sc.spawn(|| kin(bk, &b.baseline)),
                sc.spawn(|| loads(bl, &b.baseline_loads)),
                sc.spawn(|| trc.append(&markers).map_err(crate::io::flat)),
            ];
            h.map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(anyhow::anyhow!("a table writer panicked")))
            })
        });
        self.spare = markers.positions;
        results.into_iter().collect()
    }

    /// Keeps what the run needs of the block (module docs).
    fn keep(&mut self, b: Block<'_>) -> Result<(), String> {
        self.residual.add(b.model, &b.loads);
        match &mut self.kept {
            Kept::Whole(all) => all.block(b),
            Kept::Record(r) => {
                let record = Block {
                    corrected: Kinematics::default(),
                    baseline: Kinematics::default(),
                    position_reports: b.position_reports.clone(),
                    rate_reports: b.rate_reports.clone(),
                    loads: b.loads.without_loads(),
                    baseline_loads: b.baseline_loads.without_loads(),
                    ..b
                };
                r.all.block(record)?;
                if r.keep_first && r.first.is_none() {
                    let mut first = Collector::default();
                    first.block(b)?;
                    r.first = Some(first);
                }
                Ok(())
            }
        }
    }

    /// Puts every file in place and returns the outcome (whole or the record) with the rest
    /// of `s`.
    pub fn finish(self, s: Streamed) -> anyhow::Result<Finished> {
        let t = std::time::Instant::now();
        let BlockOutputs {
            corrected,
            baseline,
            trc,
            files,
            residual,
            kept,
            seconds,
            ..
        } = self;
        for f in corrected.into_iter().chain(baseline) {
            f.commit()?;
        }
        trc.commit().map_err(crate::io::flat)?;
        let seconds = seconds + t.elapsed().as_secs_f64();
        let free_residual_rms = residual.rms();
        let (outcome, whole, plotted) = match kept {
            Kept::Whole(all) => (all.into_outcome(s), true, None),
            Kept::Record(r) => {
                let (outcome, plotted) = record_outcomes(*r, s);
                (outcome, false, plotted)
            }
        };
        Ok(Finished {
            files,
            outcome,
            whole,
            plotted,
            free_residual_rms,
            seconds,
        })
    }
}

impl BlockSink for BlockOutputs {
    fn block(&mut self, b: Block<'_>) -> Result<(), String> {
        let t = std::time::Instant::now();
        self.write(&b).map_err(|e| format!("{e:#}"))?;
        self.seconds += t.elapsed().as_secs_f64();
        self.keep(b)
    }
}

/// The per-frame record as an [`Outcome`] (no kinematics, loads without joint loads), and
/// the first block's outcome for the plots.
fn record_outcomes(r: Record, s: Streamed) -> (Outcome, Option<Outcome>) {
    let plotted = r.first.map(|first| {
        // the first block's frames of everything whole-trial
        let frames = first.frames();
        let n = s.model.n_coords();
        let part = Streamed {
            settings: s.settings.clone(),
            time: s.time[..frames].to_vec(),
            measured: s.measured[..frames * n].to_vec(),
            model: s.model.clone(),
            parameters: s.parameters.clone(),
            gaps: s.gaps.clone(),
            outliers: s.outliers.clone(),
            flagged_frames: s
                .flagged_frames
                .iter()
                .copied()
                .filter(|&k| k < frames)
                .collect(),
            smoothing: s.smoothing.clone(),
            timings: Vec::new(),
            estimated_markers: s.estimated_markers.clone(),
            blocks: 1,
        };
        first.into_outcome(part)
    });
    (r.all.into_outcome(s), plotted)
}
