//! The options of `kinecon process` that choose the method's settings and the reading of the
//! external loads, as plain values: parsed and resolved here once, for the command and for
//! the Python module (`crates/python`), so that both map the same names to the same
//! [`ProcessSettings`] and [`pipeline::LoadOptions`].
//!
//! Settings: `ProcessSettings::default()`, or a settings file ([`read_settings`]), then the
//! options given on top ([`resolve_settings`]: `cutoff_hz`/`order` select the Butterworth
//! smoother and, unless `sequence` says otherwise, the paper's filter-then-project order).

use anyhow::{bail, Context};
use filter::{Cutoff, FilterSettings};
use formats::c3d::Baseline;
use natcoord::Model;
use pipeline::{ParameterSource, ProcessSettings, Sequence, Smoother};
use projection::MetricKind;
use std::path::{Path, PathBuf};

/// `--moments-in`: `jcs`, `proximal`, `distal` or `global`.
pub fn parse_moment_frame(s: &str) -> Result<gait::MomentFrame, String> {
    serde_json::from_value(serde_json::Value::String(s.to_string()))
        .map_err(|_| format!("unknown frame {s:?}: jcs, proximal, distal or global"))
}

/// `--cutoff-hz`: a frequency in Hz or `auto`.
pub fn parse_cutoff(s: &str) -> Result<Cutoff, String> {
    s.parse::<Cutoff>().map_err(|e| e.to_string())
}

/// `--metric`: `identity`, `markers`, `mass` or `unit` (each with its default constant).
pub fn parse_metric(s: &str) -> Result<MetricKind, String> {
    match s.trim().to_ascii_lowercase().as_str() {
        "identity" => Ok(MetricKind::Identity),
        "markers" => Ok(MetricKind::Markers {
            regularization: projection::DEFAULT_MARKER_REGULARIZATION,
        }),
        "mass" => Ok(MetricKind::Mass),
        "unit" => Ok(MetricKind::Unit {
            ell: projection::DEFAULT_ELL,
        }),
        other => Err(format!(
            "expected identity, markers, mass or unit, got `{other}`"
        )),
    }
}

/// `--parameters`: `model` or `estimated`.
pub fn parse_parameters(s: &str) -> Result<ParameterSource, String> {
    match s.trim().to_ascii_lowercase().as_str() {
        "model" => Ok(ParameterSource::Model),
        "estimated" => Ok(ParameterSource::Estimated),
        other => Err(format!("expected model or estimated, got `{other}`")),
    }
}

/// `--sequence` / `--method`: `joint_angles`, `project_then_smooth`, `filter_then_project`
/// or `driven` (`-` taken for `_`).
pub fn parse_sequence(s: &str) -> Result<Sequence, String> {
    let name = s.trim().to_ascii_lowercase().replace('-', "_");
    serde_json::from_value(serde_json::Value::String(name.clone())).map_err(|_| {
        format!("expected joint_angles, project_then_smooth, filter_then_project or driven, got `{name}`")
    })
}

/// `--baseline` of `convert` and `process`: `FIRST:LAST` (point frames, 1-based), `zero`,
/// `auto` or `none`; `spf` the analog samples per point frame.
pub fn parse_baseline(s: &str, spf: usize) -> anyhow::Result<Baseline> {
    match s.trim().to_ascii_lowercase().as_str() {
        "zero" => return Ok(Baseline::ZeroParameter),
        "auto" => return Ok(Baseline::Quietest),
        "none" => return Ok(Baseline::None),
        _ => {}
    }
    let (a, b) = s.split_once(':').with_context(|| {
        format!("--baseline `{s}`: expected FIRST:LAST, `zero`, `auto` or `none`")
    })?;
    let a: usize = a
        .trim()
        .parse()
        .with_context(|| format!("--baseline `{s}`"))?;
    let b: usize = b
        .trim()
        .parse()
        .with_context(|| format!("--baseline `{s}`"))?;
    if a < 1 || b < a {
        bail!("--baseline `{s}`: need 1 <= FIRST <= LAST");
    }
    Ok(Baseline::Samples {
        start: (a - 1) * spf,
        end: b * spf,
    })
}

/// Reads a ProcessSettings JSON file: errors name the file and line; unknown top-level
/// keys are refused (a typo would otherwise be silently ignored).
pub fn read_settings(path: &Path) -> anyhow::Result<ProcessSettings> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("cannot read the settings file {}", path.display()))?;
    let value: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| anyhow::anyhow!("{}: invalid JSON: {e}", path.display()))?;
    // A report.json: take its `settings` object.
    let from_report = value.get("kinecon").is_some() && value.get("settings").is_some();
    let value = if from_report {
        value["settings"].clone()
    } else {
        value
    };
    let known = serde_json::to_value(ProcessSettings::default())?;
    if let (Some(obj), Some(known)) = (value.as_object(), known.as_object()) {
        let unknown: Vec<&str> = obj
            .keys()
            .filter(|k| !known.contains_key(*k))
            .map(|k| k.as_str())
            .collect();
        if !unknown.is_empty() {
            let keys: Vec<&str> = known.keys().map(|k| k.as_str()).collect();
            bail!(
                "{}: unknown setting(s) {} (known: {})",
                path.display(),
                unknown.join(", "),
                keys.join(", ")
            );
        }
    }
    // From the text when possible, so serde's line numbers are the file's.
    let parsed: Result<ProcessSettings, serde_json::Error> = if from_report {
        serde_json::from_value(value)
    } else {
        serde_json::from_str(&text)
    };
    parsed.map_err(|e| anyhow::anyhow!("{}: invalid settings: {e}", path.display()))
}

/// The options that choose the settings, each `None` when not given (the fields are the
/// `kinecon process` options of the same names).
#[derive(Clone, Debug, Default)]
pub struct SettingsOptions {
    /// `--settings`: a ProcessSettings JSON file (or a report.json), the base.
    pub settings: Option<PathBuf>,
    /// `--cutoff-hz`.
    pub cutoff_hz: Option<Cutoff>,
    /// `--order`.
    pub order: Option<usize>,
    /// `--metric`.
    pub metric: Option<MetricKind>,
    /// `--parameters`.
    pub parameters: Option<ParameterSource>,
    /// `--sequence`.
    pub sequence: Option<Sequence>,
    /// `--method` (an alias of `--sequence`; the two are exclusive).
    pub method: Option<Sequence>,
    /// `--max-gap-frames`.
    pub max_gap_frames: Option<usize>,
    /// `--end-blend-s`.
    pub end_blend_s: Option<f64>,
    /// `--end-blend-weight`.
    pub end_blend_weight: Option<f64>,
}

/// The settings of a run and where each override came from: the base (the settings file or
/// `ProcessSettings::default()`), then every option given, validated.
pub fn resolve_settings(o: &SettingsOptions) -> anyhow::Result<(ProcessSettings, Vec<String>)> {
    if o.sequence.is_some() && o.method.is_some() {
        bail!("--sequence and --method are the same option: give one");
    }
    let mut origin = Vec::new();
    let mut s = match &o.settings {
        Some(p) => {
            origin.push(format!("base: settings file {}", p.display()));
            read_settings(p)?
        }
        None => {
            origin.push("base: ProcessSettings::default()".into());
            ProcessSettings::default()
        }
    };
    if o.cutoff_hz.is_some() || o.order.is_some() {
        let (mut fs, derivative) = match &s.smoother {
            Smoother::Butterworth { filter, derivative } => (*filter, *derivative),
            Smoother::Spline(_) => (FilterSettings::default(), filter::Method::Central),
        };
        if let Some(c) = o.cutoff_hz {
            fs.cutoff = c;
            origin.push("--cutoff-hz: Butterworth smoother".into());
        }
        if let Some(k) = o.order {
            fs.order = k;
            origin.push("--order: Butterworth smoother".into());
        }
        fs.max_gap_frames = s.max_gap_frames;
        s.smoother = Smoother::Butterworth {
            filter: fs,
            derivative,
        };
        if o.sequence.is_none() {
            s.sequence = Sequence::FilterThenProject;
            origin.push(
                "sequence filter_then_project (the paper's, with --cutoff-hz/--order)".into(),
            );
        }
    }
    if let Some(m) = &o.metric {
        s.projection.metric = m.clone();
        origin.push("--metric".into());
    }
    if let Some(p) = o.parameters {
        s.parameters = p;
        origin.push("--parameters".into());
    }
    if let Some(q) = o.sequence.or(o.method) {
        s.sequence = q;
        origin.push(if o.method.is_some() {
            "--method".into()
        } else {
            "--sequence".into()
        });
    }
    if let Some(g) = o.max_gap_frames {
        s.max_gap_frames = g;
        if let Smoother::Butterworth { filter, .. } = &mut s.smoother {
            filter.max_gap_frames = g;
        }
        origin.push("--max-gap-frames".into());
    }
    if let Some(b) = o.end_blend_s {
        s.end_blend_s = b;
        origin.push("--end-blend-s".into());
    }
    if let Some(w) = o.end_blend_weight {
        s.end_blend_weight = w;
        origin.push("--end-blend-weight".into());
    }
    s.validate().map_err(crate::io::flat)?;
    Ok((s, origin))
}

/// The options that choose how the external loads are read (the `kinecon process` options
/// of the same names).
#[derive(Clone, Debug)]
pub struct LoadArgs {
    /// `--forces`: a MOT/STO (or CSV) external-loads file.
    pub forces: Option<PathBuf>,
    /// `--external-loads`: an OpenSim ExternalLoads XML.
    pub external_loads: Option<PathBuf>,
    /// `--assign-platforms nearest` given.
    pub assign_nearest: bool,
    /// `--platform-bodies`: the candidate bodies' names (empty: the default candidates).
    pub platform_bodies: Vec<String>,
    /// `--baseline`: `auto`, `none`, `zero` or `FIRST:LAST`.
    pub baseline: Option<String>,
    /// `--load-threshold`, N.
    pub load_threshold: f64,
}

impl Default for LoadArgs {
    fn default() -> Self {
        LoadArgs {
            forces: None,
            external_loads: None,
            assign_nearest: false,
            platform_bodies: Vec::new(),
            baseline: None,
            load_threshold: pipeline::LoadOptions::default().threshold_n,
        }
    }
}

/// The external-load options for the marker file `markers` and the model: body names
/// resolved (an unknown one is an error listing the model's bodies), the baseline parsed.
pub fn load_options(
    a: &LoadArgs,
    model: &Model,
    markers: &Path,
) -> anyhow::Result<pipeline::LoadOptions> {
    if a.external_loads.is_some() && a.assign_nearest {
        bail!("--external-loads and --assign-platforms are exclusive: give one");
    }
    if !a.platform_bodies.is_empty() && !a.assign_nearest {
        bail!("--platform-bodies needs --assign-platforms nearest");
    }
    let assign: Option<Vec<usize>> = match a.assign_nearest {
        true => Some(
            a.platform_bodies
                .iter()
                .map(|b| {
                    model.body_index(b.trim()).with_context(|| {
                        let bodies: Vec<&str> =
                            model.bodies().iter().map(|b| b.name.as_str()).collect();
                        format!(
                            "--platform-bodies: the model has no body `{}` (its bodies: {})",
                            b.trim(),
                            bodies.join(", ")
                        )
                    })
                })
                .collect::<anyhow::Result<Vec<usize>>>()?,
        ),
        false => None,
    };
    let baseline = match &a.baseline {
        // the analog samples per point frame are the C3D's: resolved on reading it
        Some(s) => Some(baseline_of(s, markers)?),
        None => None,
    };
    Ok(pipeline::LoadOptions {
        forces: a.forces.clone(),
        external_loads: a.external_loads.clone(),
        assign,
        baseline,
        threshold_n: a.load_threshold,
    })
}

/// `--baseline` for the marker file `markers`: FIRST:LAST needs the C3D's analog samples per
/// frame (the file's header is read), and is an error for a file that is not a C3D.
pub fn baseline_of(s: &str, markers: &Path) -> anyhow::Result<Baseline> {
    let spf = if s.contains(':') {
        let is_c3d = markers
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("c3d"));
        if !is_c3d {
            bail!(
                "--baseline {s}: {} is not a C3D; the option applies to a C3D's force platforms",
                markers.display()
            );
        }
        formats::c3d::read(markers)
            .map_err(crate::io::flat)?
            .samples_per_frame
    } else {
        1
    };
    parse_baseline(s, spf)
}

/// What `kinecon calibrate` is told about the subject (`--mass`, `--height`, `--sex`, the
/// `--subject NAME=METRES` measurements).
#[derive(Clone, Debug, Default)]
pub struct SubjectArgs {
    /// Body mass, kg (required unless the C3D's PROCESSING:Bodymass gives it; wins over it).
    pub mass: Option<f64>,
    /// Body height, m (wins over PROCESSING:Height).
    pub height: Option<f64>,
    /// Sex, for the anthropometric tables.
    pub sex: calibrate::Sex,
    /// Measurements the template needs, m (win over the C3D's PROCESSING group).
    pub measurements: std::collections::BTreeMap<String, f64>,
}

/// The subject from what was given and, for a C3D trial, its PROCESSING group; the lines
/// saying where each value came from. Without a mass from either: an error.
pub fn subject(
    args: &SubjectArgs,
    trial: &Path,
) -> anyhow::Result<(calibrate::Subject, Vec<String>)> {
    let is_c3d = trial
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("c3d"));
    let processing = if is_c3d {
        let group = formats::c3d::group_numbers(trial, "PROCESSING")?;
        calibrate::from_processing(&group)
    } else {
        calibrate::ProcessingValues::default()
    };
    let mut sources = Vec::new();
    let mass = match (args.mass, processing.mass_kg) {
        (Some(m), p) => {
            sources.push(match p {
                Some(v) => format!("mass {m} kg from --mass (PROCESSING:Bodymass {v} kg not used)"),
                None => format!("mass {m} kg from --mass"),
            });
            m
        }
        (None, Some(v)) => {
            sources.push(format!("mass {v} kg from PROCESSING:Bodymass"));
            v
        }
        (None, None) => bail!(
            "give the body mass with --mass KG ({} has no PROCESSING:Bodymass)",
            trial.display()
        ),
    };
    let height = args.height.or(processing.height_m);
    let mut all = std::collections::BTreeMap::new();
    for (k, (v, from)) in &processing.measurements {
        if !args.measurements.contains_key(k) {
            sources.push(format!("{k} = {v} m from {from}"));
            all.insert(k.clone(), *v);
        }
    }
    for (k, v) in &args.measurements {
        sources.push(format!("{k} = {v} m from --subject"));
        all.insert(k.clone(), *v);
    }
    Ok((
        calibrate::Subject {
            mass_kg: mass,
            height_m: height,
            sex: args.sex,
            measurements: all,
        },
        sources,
    ))
}
