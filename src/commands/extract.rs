//! `spikelane extract`: labelled 12-step windows from highD or NGSIM recordings into a CSV
//! (DESIGN §2.4), with every parameter recorded in the sidecar `<out>.meta.ron`
//! ([`crate::pipeline::extract`]).

use crate::cli::values::{FormatArg, SplitKindArg};
use crate::pipeline::extract::{self, ExtractJob, Extracted};
use crate::pipeline::{Format, Recordings};
use spikelane_datasets::extract::{ExtractConfig, Extraction, meta_path};
use spikelane_datasets::lanechange::LaneChangeParams;
use spikelane_datasets::split::SplitConfig;
use spikelane_datasets::windowing::WindowParams;
use spikelane_datasets::{Label, Split, highd};
use std::path::{Path, PathBuf};

/// Flags of `spikelane extract`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Input format.
    #[arg(long, value_enum)]
    pub format: FormatArg,
    /// Input recordings: NGSIM files; highD directories, `NN_tracks.csv` (or any of the three
    /// files of a recording) or recording prefixes `DIR/NN`.
    #[arg(long, num_args = 1.., required = true)]
    pub input: Vec<PathBuf>,
    /// Output windows CSV (the parameters go to `<out>.meta.ron`).
    #[arg(long)]
    pub out: PathBuf,
    /// Intention horizon H (s): windows ending in [t_s − H, t_c) get the change's direction.
    #[arg(long, default_value_t = 3.0)]
    pub horizon: f64,
    /// Time between window steps (s).
    #[arg(long, default_value_t = 0.1)]
    pub step: f64,
    /// A window ends at every STRIDE-th step.
    #[arg(long, default_value_t = 1)]
    pub stride: usize,
    /// Keep windows need no lane crossing within this margin (s) before and after;
    /// default: horizon + 3.
    #[arg(long)]
    pub margin: Option<f64>,
    /// Lateral speed towards the new lane that marks a manoeuvre's initiation (m/s).
    #[arg(long, default_value_t = 0.2)]
    pub threshold: f64,
    /// Minimum time in the new lane for a lane change (s).
    #[arg(long, default_value_t = 1.0)]
    pub persist: f64,
    /// How far back from t_c the initiation may lie (s).
    #[arg(long, default_value_t = 5.0)]
    pub max_initiation: f64,
    /// Split: vehicle, recording (highD), time, random (the paper's protocol), none (all test).
    #[arg(long, value_enum, default_value_t = SplitKindArg::Vehicle)]
    pub split: SplitKindArg,
    /// Fractions train,val,test.
    #[arg(long, value_delimiter = ',', num_args = 3, default_values_t = [0.7, 0.15, 0.15])]
    pub fractions: Vec<f64>,
    /// Seed of the split.
    #[arg(long, default_value_t = 42)]
    pub seed: u64,
    /// Window of the causal differentiator for lateral speed/acceleration (NGSIM), seconds.
    #[arg(long, default_value_t = 0.6)]
    pub slope_window: f64,
    /// NGSIM frame rate (Hz).
    #[arg(long, default_value_t = 10.0)]
    pub frame_rate: f64,
    /// NGSIM lane centres in Local_X feet (comma-separated), instead of Lane_ID or inference.
    #[arg(long, value_delimiter = ',')]
    pub lane_centres: Option<Vec<f64>>,
    /// Print a JSON summary on stdout instead of the table: keys `out`, `meta`, `windows`,
    /// `lane_changes`, `summary` (per split: `windows` [keep, left, right], `lane_changes_left`,
    /// `lane_changes_right`), `lanes`, `stats`.
    #[arg(long)]
    pub json: bool,
}

impl Args {
    /// The extraction these flags describe.
    pub fn job(&self) -> anyhow::Result<ExtractJob> {
        let fractions: [f64; 3] = self
            .fractions
            .clone()
            .try_into()
            .map_err(|_| anyhow::anyhow!("--fractions takes three numbers"))?;
        Ok(ExtractJob {
            recordings: Recordings {
                format: self.format.into(),
                inputs: self.input.clone(),
            },
            config: ExtractConfig {
                window: WindowParams {
                    step_s: self.step,
                    horizon_s: self.horizon,
                    margin_s: self
                        .margin
                        .unwrap_or(extract::default_margin_s(self.horizon)),
                    stride: self.stride,
                },
                lane_change: LaneChangeParams {
                    persist_s: self.persist,
                    threshold: self.threshold,
                    max_initiation_s: self.max_initiation,
                },
                split: SplitConfig {
                    kind: self.split.into(),
                    fractions,
                    seed: self.seed,
                },
                slope_window_s: self.slope_window,
                ngsim_frame_rate: self.frame_rate,
                lane_centres_ft: self.lane_centres.clone(),
            },
        })
    }
}

/// Runs `spikelane extract`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let job = args.job()?;
    let read = files_read(&job.recordings);
    let read: Vec<&Path> = read.iter().map(PathBuf::as_path).collect();
    crate::output::check_out("--out", &args.out, &read)?;
    crate::output::check_out("--out's sidecar", &meta_path(&args.out), &read)?;
    let x = extract::extract(&job)?;
    extract::write(&args.out, &x)?;
    let meta = meta_path(&args.out);
    tracing::info!(
        "wrote {} windows to {} and parameters to {}",
        x.extraction.windows.len(),
        args.out.display(),
        meta.display()
    );
    if args.json {
        let Extracted {
            extraction,
            meta: m,
        } = &x;
        let summary = serde_json::json!({
            "out": args.out.display().to_string(),
            "meta": meta.display().to_string(),
            "windows": extraction.windows.len(),
            "lane_changes": extraction.lane_changes.len(),
            "summary": m.summary,
            "lanes": m.lanes,
            "stats": m.stats,
        });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        print!("{}", report(&x.extraction));
    }
    Ok(())
}

/// The files an extraction of `recordings` reads (for highD, the three of each recording; the
/// inputs as given when they do not resolve, which the extraction then reports).
fn files_read(recordings: &Recordings) -> Vec<PathBuf> {
    match recordings.format {
        Format::Ngsim => recordings.inputs.clone(),
        Format::Highd => highd::recordings(&recordings.inputs).map_or_else(
            |_| recordings.inputs.clone(),
            |r| {
                r.into_iter()
                    .flat_map(|p| [p.tracks, p.tracks_meta, p.recording_meta])
                    .collect()
            },
        ),
    }
}

/// The text printed on stdout: lanes, then per split the windows per class and the lane
/// changes per direction.
fn report(x: &Extraction) -> String {
    let mut out = String::new();
    for l in &x.lanes {
        let dir = l
            .direction
            .map_or(String::new(), |d| format!(" direction {d}"));
        let centres: Vec<String> = l.centres_m.iter().map(|c| format!("{c:.2}")).collect();
        out += &format!(
            "lanes {}{dir} ({}): centres {} m\n",
            l.source,
            l.method,
            centres.join(", ")
        );
    }
    let s = x.summary();
    out += &format!(
        "{:<6} {:>8} {:>8} {:>8} {:>10} {:>10}\n",
        "split",
        Label::Keep.name(),
        Label::Left.name(),
        Label::Right.name(),
        "lc_left",
        "lc_right"
    );
    for split in Split::ALL {
        let t = s.of(split);
        out += &format!(
            "{:<6} {:>8} {:>8} {:>8} {:>10} {:>10}\n",
            split.name(),
            t.windows[0],
            t.windows[1],
            t.windows[2],
            t.lane_changes_left,
            t.lane_changes_right
        );
    }
    if s.unsplit_lane_changes != [0, 0] {
        out += &format!(
            "lane changes (random split, in no split): left {}, right {}\n",
            s.unsplit_lane_changes[0], s.unsplit_lane_changes[1]
        );
    }
    out
}
