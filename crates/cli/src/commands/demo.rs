//! `kinecon demo`: the built-in reference end to end. The four-DOF mechanism of
//! `shared/bench/four_dof/SPEC.md` (`synth::four_dof_model()`, `synth::Motion::default()`)
//! is generated exactly (`synth::generate`), σ = 3 mm Gaussian noise is added to the markers
//! (`synth::add_noise`, seed 20261212), and the noisy trial goes through `kinecon process`
//! with the default settings against the exact truth.
//!
//! `DIR/input/` holds the synthetic inputs and the truth (`model.json`, `markers_noisy.trc`,
//! `markers_true.trc`, `external_forces.mot`, `truth_natural.csv`, `truth_loads.csv`,
//! `truth_joints.csv`) so `process` can be rerun on them; `DIR/` holds everything `process`
//! writes. The accuracy tables (RMS errors against the truth, filtered-only vs corrected,
//! interior and all frames) go to standard output.

use anyhow::{bail, Context};
use std::path::PathBuf;

/// Noise of the demo, mm.
pub const NOISE_MM: f64 = 3.0;
/// Seed of the demo's noise.
pub const SEED: u64 = 20261212;

/// Arguments of `kinecon demo`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output directory (created if needed).
    #[arg(long, short = 'o', default_value = "kinecon-demo")]
    pub out: PathBuf,
    /// No progress bars.
    #[arg(long, short = 'q')]
    pub quiet: bool,
}

/// Runs `kinecon demo`.
pub fn run(args: Args) -> anyhow::Result<()> {
    // `DIR/` with its `input/` is one set: the inputs are generated into the staging folder
    // and processed there
    let set = cli::output_set::OutputSet::begin("demo", &args.out, &[])?;
    let place = super::process::Place::of(&set);
    let input = args.out.join("input");
    let input_dir = place.actual(&input);
    std::fs::create_dir_all(&input_dir)
        .with_context(|| format!("cannot create the output directory {}", input.display()))?;

    // The synthetic inputs and the truth, exactly as `kinecon synth` writes them.
    println!(
        "kinecon demo: the four-DOF reference (SPEC motion, 201 frames at 100 Hz) with σ = {NOISE_MM} mm marker noise (seed {SEED})"
    );
    let synth_args = super::synth::Args {
        command: None,
        out: Some(input.clone()),
        noise_mm: NOISE_MM,
        seed: SEED,
        rate: None,
        duration: None,
        motion: None,
    };
    let written = super::synth::write_reference(&synth_args, &input_dir)
        .context("writing the synthetic inputs")?;
    super::synth::print_reference(&written, &input);
    let model_path = input.join("model.json");
    cli::io::write_text(&place.actual(&model_path), synth::FOUR_DOF_MODEL_JSON, &[])?;
    println!("  {}", model_path.display());

    let pargs = super::process::Args {
        model: model_path.clone(),
        markers: input.join("markers_noisy.trc"),
        forces: Some(input.join("external_forces.mot")),
        cutoff_hz: None,
        order: None,
        metric: None,
        settings: None,
        parameters: None,
        sequence: None,
        method: None,
        external_loads: None,
        assign_platforms: None,
        platform_bodies: Vec::new(),
        baseline: None,
        load_threshold: pipeline::LoadOptions::default().threshold_n,
        max_gap_frames: None,
        end_blend_s: None,
        end_blend_weight: None,
        truth: Some(input.clone()),
        trim_s: 0.1,
        out: args.out.clone(),
        quiet: args.quiet,
        no_plots: false,
        moments_in: None,
        mass: None,
    };
    let p = super::process::execute_in(&pargs, &place)?;
    if p.comparison.is_none() {
        bail!("internal: no comparison against the truth");
    }
    set.commit()?;
    for w in &p.warnings {
        eprintln!("warning: {w}");
    }
    for n in &p.notes {
        eprintln!("note: {n}");
    }
    println!();
    print!("{}", super::process::summary(&p, &args.out));
    let Some(c) = &p.comparison else {
        bail!("internal: no comparison against the truth");
    };
    let beats_int =
        cli::report::corrected_beats_filtered(&c.filtered_interior, &c.corrected_interior);
    let beats_all = cli::report::corrected_beats_filtered(&c.filtered_all, &c.corrected_all);
    println!(
        "\ncorrected beats filtered-only on every figure: interior {}, all frames {}",
        if beats_int { "yes" } else { "NO" },
        if beats_all { "yes" } else { "NO" }
    );
    println!(
        "\nrerun: kinecon process --model {} --markers {} --forces {} --truth {} --out {}",
        model_path.display(),
        input.join("markers_noisy.trc").display(),
        input.join("external_forces.mot").display(),
        input.display(),
        args.out.join("rerun").display()
    );
    Ok(())
}
