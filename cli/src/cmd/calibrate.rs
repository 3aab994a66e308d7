//! `leverarm calibrate`: calibrate an array from its own log (`docs/calibration.md`) and write
//! the calibrated layout (and, with `--report`, the report as JSON).
//!
//! Input columns, found by name in the header: `t` (s, increasing), `a1` … `aN` (m/s², the
//! raw readings of the layout's accelerometers in layout order) and, for gyro triad `j` of the
//! layout's `gyros`, `gjx,gjy,gjz` (rad/s, in the chip's own axes). The layout is the nominal
//! one (or an earlier calibration to start from) and needs at least one gyro triad.
//!
//! The log is read whole, then calibrated ([`leverarm::calibration::calibrate`]); progress
//! goes to stderr on a terminal. Ctrl-C stops the calibration and nothing is written; so does
//! any error. The outputs appear together, after the calibration has succeeded.

use crate::CliError;
use crate::array_input::gyro_columns;
use crate::csv_in::CsvReader;
use crate::design::reading_columns;
use crate::options::Bounds;
use crate::output::{Input, Output};
use leverarm::array::Layout;
use leverarm::calibration::{
    CalibrationError, CalibrationLog, CalibrationOptions, RestDetection, RestIntervals, Stage,
    calibrate,
};
use leverarm_tools::interrupt::Interrupts;
use leverarm_tools::json::pretty;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::Ordering;

/// Local gravity, m/s²: 9.7 to 9.9 covers the Earth's surface.
const GRAVITY: Bounds = Bounds::new(9.7, 9.9, "m/s²");

/// Options of `leverarm calibrate`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The nominal layout (JSON or TOML) with its gyro triads, or an earlier calibration.
    #[arg(long, value_name = "FILE")]
    pub layout: PathBuf,
    /// The log: a CSV with t, a1..aN and g1x,g1y,g1z,... (one triad per gyro of the layout).
    #[arg(long, value_name = "CSV")]
    pub input: PathBuf,
    /// The calibrated layout (JSON), written only when the calibration succeeds.
    #[arg(long, value_name = "JSON")]
    pub output: PathBuf,
    /// The calibration report (JSON): residuals, noise, closure, gauges, the directions the
    /// log leaves undetermined and what would determine them.
    #[arg(long, value_name = "JSON")]
    pub report: Option<PathBuf>,
    /// Local gravity, m/s², in [9.7, 9.9] (default 9.80665): the magnitude of the specific
    /// force at rest.
    #[arg(long, value_name = "M_S2", value_parser = |s: &str| GRAVITY.parse(s))]
    pub gravity: Option<f64>,
    /// The intervals at rest, in seconds of the log's time, instead of detecting them:
    /// START:END,START:END,... in increasing order.
    #[arg(long, value_name = "INTERVALS", value_parser = parse_intervals)]
    pub rest: Option<Intervals>,
}

/// Intervals at rest given on the command line.
#[derive(Debug, Clone, PartialEq)]
pub struct Intervals(pub Vec<(f64, f64)>);

/// `START:END,START:END,...` as intervals (each finite, START < END; the library checks the
/// order and that they lie in the log).
fn parse_intervals(s: &str) -> Result<Intervals, String> {
    let mut out = Vec::new();
    for (k, part) in s.split(',').enumerate() {
        let (a, b) = part
            .split_once(':')
            .ok_or_else(|| format!("interval {} is not START:END", k + 1))?;
        let number = |v: &str| crate::options::parse_finite(v.trim());
        let (a, b) = (number(a)?, number(b)?);
        if a >= b {
            return Err(format!(
                "interval {}: its start is not before its end",
                k + 1
            ));
        }
        out.push((a, b));
    }
    Ok(Intervals(out))
}

/// Read the whole log: the time, the accelerometer readings and the gyro readings, row-major.
fn read_log(args: &Args, layout: &Layout) -> Result<CalibrationLog, CliError> {
    let mut csv = CsvReader::open(&args.input)?;
    let (n, m) = (layout.sensors().len(), layout.gyros().len());
    let time = csv.columns(&["t"])?;
    let accel = csv.columns(&reading_columns(n))?;
    let gyro = csv.columns(&gyro_columns(m))?;
    let (mut t, mut a, mut g) = (Vec::new(), Vec::new(), Vec::new());
    let (mut ta, mut aa, mut ga) = ([0.0], vec![0.0; n], vec![0.0; 3 * m]);
    let mut previous: Option<f64> = None;
    while csv.next_record()? {
        csv.parse(&time, &mut ta)?;
        csv.parse(&accel, &mut aa)?;
        csv.parse(&gyro, &mut ga)?;
        if let Some(p) = previous
            && ta[0] <= p
        {
            return Err(CliError::Csv {
                path: args.input.clone(),
                line: Some(csv.line()),
                column: Some("t".to_owned()),
                message: format!("time {} s does not follow {p} s: t must increase", ta[0]),
            });
        }
        previous = Some(ta[0]);
        t.push(ta[0]);
        a.extend_from_slice(&aa);
        g.extend_from_slice(&ga);
    }
    CalibrationLog::new(t, a, g, n, m).map_err(|e| calibration_error(args, e))
}

/// A calibration error as the CLI reports it: about the log (`--input`), the layout
/// (`--layout`), an option, or the computation.
fn calibration_error(args: &Args, e: CalibrationError) -> CliError {
    let message = e.to_string();
    match e {
        CalibrationError::NoGyro | CalibrationError::Nominal(_) => CliError::LayoutFile {
            path: args.layout.clone(),
            read_as: None,
            line: None,
            column: None,
            message,
        },
        CalibrationError::BadInterval { .. } => CliError::option("--rest", message),
        CalibrationError::Parameter(_) => CliError::option("--gravity", message),
        CalibrationError::Stopped => {
            CliError::compute("calibrate: stopped by Ctrl-C; nothing was written".to_owned())
        }
        CalibrationError::Diverged(_) | CalibrationError::Invalid(_) => {
            CliError::compute(format!("calibrate: {message}; nothing was written"))
        }
        _ => CliError::Csv {
            path: args.input.clone(),
            line: None,
            column: None,
            message: format!("{message}; nothing was written"),
        },
    }
}

/// Run the calibration and write its outputs.
///
/// # Errors
/// Layout and CSV errors naming file, line and column; a log that cannot calibrate the array
/// (no rest, too few orientations, too little motion, a direction that more motion would
/// determine) named as such; an output that is an input; write errors; Ctrl-C.
pub fn run(args: &Args) -> Result<(), CliError> {
    let layout =
        crate::layouts::load_layout(&crate::layouts::LayoutSource::File(args.layout.clone()))?;
    if layout.gyros().is_empty() {
        return Err(calibration_error(args, CalibrationError::NoGyro));
    }
    if let Some(r) = &args.report
        && crate::output::same_target(r, &args.output)
    {
        return Err(CliError::option(
            "--report",
            format!("`{}` is the same file as --output", r.display()),
        ));
    }
    let inputs = [
        Input {
            option: "--input",
            path: &args.input,
        },
        Input {
            option: "--layout",
            path: &args.layout,
        },
    ];
    // the outputs are checked, and their temporary files made, before the work
    let mut layout_out = Output::create("--output", &args.output, &inputs)?;
    let mut report_out = match &args.report {
        Some(p) => Some(Output::create("--report", p, &inputs)?),
        None => None,
    };
    let log = read_log(args, &layout)?;

    let mut options = CalibrationOptions::default();
    if let Some(g) = args.gravity {
        options.gravity = g;
    }
    if let Some(Intervals(i)) = &args.rest {
        options.rest = RestIntervals::Given {
            intervals: i.clone(),
            pose_window: RestDetection::default().pose_window,
        };
    }
    let terminal = std::io::stderr().is_terminal();
    let cancel = Interrupts::soft();
    let mut progress = |stage: Stage| {
        if terminal {
            let line = match stage {
                Stage::Start => "calibrate: starting point".to_owned(),
                Stage::Step { iteration, cost } => {
                    format!("calibrate: step {iteration}, cost {cost:.6e}")
                }
                _ => "calibrate: covariance and report".to_owned(),
            };
            eprint!("\r\x1b[2K{line}");
        }
        !cancel.load(Ordering::Relaxed)
    };
    let result = calibrate(&layout, &log, &options, &mut progress);
    Interrupts::hard();
    if terminal {
        eprint!("\r\x1b[2K");
    }
    let calibration = result.map_err(|e| calibration_error(args, e))?;

    let layout_json = pretty(&calibration.layout)?;
    let report_json = match report_out {
        Some(_) => Some(pretty(&calibration.report)?),
        None => None,
    };
    layout_out.emit(format_args!("{layout_json}\n"))?;
    if let (Some(out), Some(json)) = (&mut report_out, &report_json) {
        out.emit(format_args!("{json}\n"))?;
    }
    layout_out.finish()?;
    if let Some(out) = report_out {
        out.finish()?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_parse_and_refuse_what_is_not_one() {
        assert_eq!(
            parse_intervals("0:2.5, 4:7").unwrap(),
            Intervals(vec![(0.0, 2.5), (4.0, 7.0)])
        );
        assert!(parse_intervals("3").unwrap_err().contains("interval 1"));
        assert!(
            parse_intervals("0:1,5:2")
                .unwrap_err()
                .contains("interval 2")
        );
        assert!(parse_intervals("0:nan").is_err());
    }
}
