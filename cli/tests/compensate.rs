//! End-to-end tests of `leverarm compensate`: round trips on CSVs generated here from the
//! library's simulator with perfect sensors (the output force equals the truth), the options'
//! defaults and synonyms, `leverarm simulate` piped into it, and every bad-input case (one
//! line on stderr, exit code 2, no output file).

use leverarm::array::{Layout, config1, config2};
use leverarm::kinematics::{BodyAxes, level};
use leverarm::sim::{
    AccelErrorModel, Sampling, Scenario, SensorModel, SimRun, Simulation, TriadModel, Trial,
};
use nalgebra::Vector3;

mod common;
use common::{files, input_error, leverarm, ok, stderr, write};

type V3 = Vector3<f64>;

const RATE: f64 = 200.0;
const HEADER: &str = "t,fx,fy,fz,wdx,wdy,wdz,roll,pitch,centripetal_mode,status";

/// A compensate output: the nine numeric columns, the mode and the status of each row.
struct Compensated {
    rows: Vec<[f64; 9]>,
    modes: Vec<String>,
    statuses: Vec<String>,
}

fn parse_output(text: &str) -> Compensated {
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(HEADER));
    let mut c = Compensated {
        rows: Vec::new(),
        modes: Vec::new(),
        statuses: Vec::new(),
    };
    for l in lines {
        let cells: Vec<&str> = l.split(',').collect();
        assert_eq!(cells.len(), 11, "{l}");
        c.rows
            .push(std::array::from_fn(|k| cells[k].parse().unwrap()));
        c.modes.push(cells[9].to_owned());
        c.statuses.push(cells[10].to_owned());
    }
    c
}

/// A perfect-sensor run: `layout`'s array and a triad at `r`.
fn perfect(layout: &Layout, r: V3, scenario: &Scenario, seconds: f64) -> SimRun {
    let sensors = SensorModel::ideal(layout)
        .unwrap()
        .with_triad(TriadModel::new(r, AccelErrorModel::ideal()).unwrap());
    Simulation::from_scenario(scenario, Sampling::new(RATE, seconds).unwrap(), sensors)
        .unwrap()
        .run(Trial::new(5, 0))
        .unwrap()
}

/// The run as an input CSV: columns scrambled, an extra text column, numbers in round-trip
/// form. `corrupt` replaces one cell (line number, column name, text).
fn input_csv(run: &SimRun, corrupt: Option<(usize, &str, &str)>) -> String {
    let n = run.sensors();
    let mut names: Vec<String> = vec!["fz".into(), "wy".into(), "note".into(), "t".into()];
    names.extend((1..=n).rev().map(|i| format!("a{i}")));
    names.extend(["wx", "fx", "wz", "fy"].map(str::to_owned));
    let mut text = names.join(",") + "\n";
    let triad = run.triad().unwrap();
    for (k, (w, f)) in run.gyro().iter().zip(triad).enumerate() {
        let a = run.array_row(k);
        let line = k + 2;
        let cells: Vec<String> = names
            .iter()
            .map(|name| {
                if let Some((l, c, v)) = corrupt
                    && l == line
                    && c == name
                {
                    return v.to_owned();
                }
                match name.as_str() {
                    "t" => format!("{}", run.t()[k]),
                    "note" => "x".to_owned(),
                    "wx" => format!("{}", w.x),
                    "wy" => format!("{}", w.y),
                    "wz" => format!("{}", w.z),
                    "fx" => format!("{}", f.x),
                    "fy" => format!("{}", f.y),
                    "fz" => format!("{}", f.z),
                    a_i => {
                        let i: usize = a_i[1..].parse().unwrap();
                        format!("{:e}", a[i - 1])
                    }
                }
            })
            .collect();
        text += &cells.join(",");
        text += "\n";
    }
    text
}

fn r() -> V3 {
    V3::new(0.8, -0.3, 0.5)
}

const LEVER_ARM: &str = "--lever-arm=0.8,-0.3,0.5";

/// The worst force and ω̇ error of an output against the run's truth, from row `from`.
fn worst(out: &Compensated, run: &SimRun, from: usize) -> (f64, f64, f64) {
    assert_eq!(out.rows.len(), run.len());
    let mut e = (0.0f64, 0.0f64, 0.0f64);
    for (k, row) in out.rows.iter().enumerate().skip(from) {
        assert_eq!(row[0], run.t()[k], "t is copied");
        let f = V3::new(row[1], row[2], row[3]);
        let wd = V3::new(row[4], row[5], row[6]);
        let truth = run.true_specific_force()[k];
        e.0 = e.0.max((f - truth).norm());
        e.1 = e.1.max((wd - run.true_angular_acceleration()[k]).norm());
        let l = level(&truth, BodyAxes::RightForwardUp);
        e.2 =
            e.2.max((row[7] - l.roll).abs().max((row[8] - l.pitch).abs()));
    }
    e
}

fn busy() -> Scenario {
    Scenario::HighDynamic.plus(Scenario::paper_vibration(3.0))
}

#[test]
fn perfect_sensors_round_trip_to_the_reference_force() {
    let dir = tempfile::tempdir().unwrap();
    for (preset, layout) in [
        ("config1", config1(0.05).unwrap()),
        // config2 is not gyro-free: without --mode the array estimator falls back to
        // gyro-aided
        ("config2", config2(0.05).unwrap()),
    ] {
        let run = perfect(&layout, r(), &busy(), 1.0);
        write(dir.path(), "in.csv", &input_csv(&run, None));
        let o = leverarm(
            dir.path(),
            &[
                "compensate",
                LEVER_ARM,
                "--rate",
                "200",
                "--centripetal",
                "mechanical",
                "--preset",
                preset,
                "--arm",
                "0.05",
                "--input",
                "in.csv",
                "--output",
                "out.csv",
            ],
        );
        assert!(ok(&o).is_empty());
        let out = parse_output(&std::fs::read_to_string(dir.path().join("out.csv")).unwrap());
        assert!(out.modes.iter().all(|m| m == "mechanical"));
        let (ef, ewd, el) = worst(&out, &run, 0);
        println!("{preset}: force {ef:.2e} m/s², ω̇ {ewd:.2e} rad/s², level {el:.2e} rad");
        assert!(
            ef < 1e-9 && ewd < 1e-9 && el < 1e-10,
            "{preset}: {ef} {ewd} {el}"
        );
    }
}

#[test]
fn differentiated_rates_are_exact_on_a_ramp() {
    // constant ω̇: first differences of the gyro are exact from the second row on
    let dir = tempfile::tempdir().unwrap();
    let run = perfect(
        &config1(0.05).unwrap(),
        r(),
        &Scenario::Ramp {
            alpha_deg_s2: 500.0,
        },
        1.0,
    );
    write(dir.path(), "in.csv", &input_csv(&run, None));
    let args = [
        "compensate",
        LEVER_ARM,
        "--rate",
        "200",
        "--centripetal",
        "mechanical",
        "--input",
        "in.csv",
    ];
    let out = parse_output(&ok(&leverarm(dir.path(), &args)));
    let (ef, ewd, _) = worst(&out, &run, 1);
    assert!(ef < 1e-9 && ewd < 1e-9, "{ef} {ewd}");
    // the same with the differentiating source named
    let mut named = args.to_vec();
    named.extend(["--tangential", "differentiate"]);
    assert_eq!(
        ok(&leverarm(dir.path(), &named)),
        ok(&leverarm(dir.path(), &args))
    );
}

#[test]
fn defaults_and_synonyms() {
    let dir = tempfile::tempdir().unwrap();
    let run = perfect(&config1(0.05).unwrap(), r(), &busy(), 1.0);
    write(dir.path(), "in.csv", &input_csv(&run, None));
    let base = [
        "compensate",
        LEVER_ARM,
        "--rate",
        "200",
        "--input",
        "in.csv",
    ];
    let with = |extra: &[&str]| {
        let mut a = base.to_vec();
        a.extend_from_slice(extra);
        ok(&leverarm(dir.path(), &a))
    };
    // default: threshold strategy (starts in mechanical + low-pass), array source with a layout
    let default = with(&["--preset", "config1", "--arm", "0.05"]);
    let bound = 0.2f64.to_radians().to_string();
    let explicit = with(&[
        "--preset",
        "config1",
        "--arm",
        "0.05",
        "--centripetal",
        "threshold",
        "--tangential",
        "array",
        "--mode",
        "gyro-free",
        "--cutoff",
        "0.5",
        "--order",
        "2",
        "--gyro-error-bound",
        &bound,
        "--trust-periods",
        "2",
        "--max-period",
        "200",
        "--body-axes",
        "right-forward-up",
    ]);
    assert_eq!(default, explicit);
    let out = parse_output(&default);
    assert!(
        out.modes.iter().all(|m| m == "mechanical-low-pass"),
        "still deciding"
    );
    assert!(out.statuses.iter().all(|s| s == "valid"));
    // the filters start settled on the first row's f − ω̇ × r − ω × (ω × r), which perfect
    // sensors make the truth, and that is also what the mechanical + low-pass mode feeds
    // them: the first output is the truth, where low-pass would have kept a centripetal term
    // of over 1 m/s²
    let first = V3::new(out.rows[0][1], out.rows[0][2], out.rows[0][3]);
    let (truth, w) = (run.true_specific_force()[0], run.gyro()[0]);
    let kept = w.cross(&w.cross(&r())).norm();
    assert!(kept > 1.0);
    assert!((first - truth).norm() < 1e-9 * kept, "{first} vs {truth}");
    // ω̇ comes from the array
    let (_, ewd, _) = worst(&out, &run, 0);
    assert!(ewd < 1e-9, "{ewd}");
    // without a layout: differentiate, whose first row has no ω̇ yet and says so
    let differentiated = with(&["--tangential", "differentiate"]);
    assert_eq!(with(&[]), differentiated);
    let d = parse_output(&differentiated);
    assert_eq!(d.statuses[0], "warming-up");
    assert_eq!(d.rows[0][4..7], [0.0; 3]);
    assert!(d.statuses[1..].iter().all(|s| s == "valid"));
    // levelling in the FRD convention: the same force, other angles
    let frd = parse_output(&with(&[
        "--preset",
        "config1",
        "--arm",
        "0.05",
        "--body-axes",
        "forward-right-down",
    ]));
    let paper = parse_output(&default);
    for (a, b) in frd.rows.iter().zip(&paper.rows) {
        assert_eq!(a[..7], b[..7]);
        let f = V3::new(a[1], a[2], a[3]);
        let l = level(&f, BodyAxes::ForwardRightDown);
        assert_eq!([a[7], a[8]], [l.roll, l.pitch]);
    }
    // none and low-pass are synonyms, and report ω̇ as zero
    let none = with(&["--tangential", "none"]);
    assert_eq!(none, with(&["--tangential", "low-pass"]));
    assert!(parse_output(&none).rows.iter().all(|r| r[4..7] == [0.0; 3]));
    // each strategy names its mode
    for (c, m) in [
        ("low-pass", "low-pass"),
        ("mechanical", "mechanical"),
        ("mechanical-low-pass", "mechanical-low-pass"),
    ] {
        let out = parse_output(&with(&["--centripetal", c]));
        assert!(out.modes.iter().all(|x| x == m), "{c}");
    }
    // a steady turn is not periodic: the threshold strategy stays in mechanical + low-pass
    let turn = perfect(
        &config1(0.05).unwrap(),
        r(),
        &Scenario::Ramp { alpha_deg_s2: 30.0 },
        2.0,
    );
    write(dir.path(), "turn.csv", &input_csv(&turn, None));
    let out = parse_output(&ok(&leverarm(
        dir.path(),
        &[
            "compensate",
            LEVER_ARM,
            "--rate",
            "200",
            "--input",
            "turn.csv",
        ],
    )));
    assert!(out.modes.iter().all(|m| m == "mechanical-low-pass"));
}

#[test]
fn reads_the_output_of_simulate() {
    let dir = tempfile::tempdir().unwrap();
    let sim = leverarm(
        dir.path(),
        &[
            "simulate",
            "--scenario",
            "vibration",
            "--freq",
            "2",
            "--amplitude",
            "5",
            "--duration",
            "2",
            "--rate",
            "200",
            "--seed",
            "1",
            "--preset",
            "config1",
            "--arm",
            "0.05",
            LEVER_ARM,
            "--accel-bias",
            "0",
            "--gyro-error=0,0,0",
            "--output",
            "sim.csv",
        ],
    );
    if sim.status.code() == Some(2) && stderr(&sim).contains("unrecognized subcommand") {
        println!("`leverarm simulate` does not exist: skipped");
        return;
    }
    ok(&sim);
    let out = parse_output(&ok(&leverarm(
        dir.path(),
        &[
            "compensate",
            LEVER_ARM,
            "--rate",
            "200",
            "--centripetal",
            "mechanical",
            "--preset",
            "config1",
            "--arm",
            "0.05",
            "--input",
            "sim.csv",
        ],
    )));
    // the simulation's own truth columns
    let text = std::fs::read_to_string(dir.path().join("sim.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let truth = [
        col("true_fx"),
        col("true_fy"),
        col("true_fz"),
        col("true_wdx"),
        col("true_wdy"),
        col("true_wdz"),
    ];
    let mut worst = 0.0f64;
    for (row, line) in out.rows.iter().zip(lines) {
        let cells: Vec<f64> = line.split(',').map(|c| c.parse().unwrap()).collect();
        for (k, &c) in truth.iter().enumerate() {
            worst = worst.max((row[k + 1] - cells[c]).abs());
        }
        assert_eq!(row[0], cells[col("t")]);
    }
    assert_eq!(out.rows.len(), 401);
    assert!(worst < 1e-9, "{worst}");
}

#[test]
fn bad_inputs_are_one_line_errors_without_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let run = perfect(&config1(0.05).unwrap(), r(), &busy(), 0.3);
    write(d, "good.csv", &input_csv(&run, None));
    let args = |input: &str, extra: &[&str]| {
        let mut a = vec![
            "compensate",
            LEVER_ARM,
            "--rate",
            "200",
            "--preset",
            "config1",
            "--arm",
            "0.05",
            "--input",
        ];
        a.push(input);
        a.extend(["--output", "out.csv"]);
        a.extend_from_slice(extra);
        a.into_iter().map(str::to_owned).collect::<Vec<String>>()
    };
    let run_cli = |a: &[String]| {
        let refs: Vec<&str> = a.iter().map(String::as_str).collect();
        leverarm(d, &refs)
    };
    let before = files(d);

    // cells: unparsable, non-finite, empty; a short row; a missing column
    for (name, corrupt, needles) in [
        (
            "text.csv",
            (30, "a4", "1.2.3"),
            vec!["text.csv, line 30, column `a4`", "cannot parse `1.2.3`"],
        ),
        (
            "nan.csv",
            (12, "wy", "NaN"),
            vec!["nan.csv, line 12, column `wy`", "not finite"],
        ),
        (
            "inf.csv",
            (5, "fz", "-inf"),
            vec!["line 5, column `fz`", "not finite"],
        ),
        (
            "empty.csv",
            (7, "t", ""),
            vec!["line 7, column `t`", "empty value"],
        ),
    ] {
        write(d, name, &input_csv(&run, Some(corrupt)));
        input_error(&run_cli(&args(name, &[])), &needles);
    }
    // the first data row loses its `note` cell
    write(
        d,
        "short.csv",
        &input_csv(&run, None).replacen(",x,", ",", 1),
    );
    input_error(
        &run_cli(&args("short.csv", &[])),
        &["short.csv, line 2: expected 14 fields as in the header, found 13"],
    );
    let no_fx = input_csv(&run, None).replacen("fx", "gx", 1);
    write(d, "nofx.csv", &no_fx);
    input_error(
        &run_cli(&args("nofx.csv", &[])),
        &["nofx.csv, line 1: missing column fx in the header"],
    );
    let no_a = input_csv(&run, None)
        .replacen("a3", "b3", 1)
        .replacen("t,", "time,", 1);
    write(d, "noa.csv", &no_a);
    input_error(
        &run_cli(&args("noa.csv", &[])),
        &["missing columns t, a3 in the header"],
    );
    // rows not 1/rate apart (a dropped row), or the wrong --rate
    let full = input_csv(&run, None);
    let mut gap: Vec<&str> = full.lines().collect();
    gap.remove(20); // line 21: the row at line 22 now follows the one at line 20
    write(d, "gap.csv", &(gap.join("\n") + "\n"));
    input_error(
        &run_cli(&args("gap.csv", &[])),
        &[
            "gap.csv, line 21, column `t`",
            "time step 0.01 s does not match --rate 200 Hz",
        ],
    );
    let mut wrong_rate = args("good.csv", &[]);
    wrong_rate[3] = "50".into();
    input_error(
        &run_cli(&wrong_rate),
        &["line 3, column `t`: time step 0.005 s does not match --rate 50 Hz"],
    );
    // a missing input, a broken layout file
    input_error(
        &run_cli(&args("missing.csv", &[])),
        &["cannot read input CSV `missing.csv`"],
    );
    write(
        d,
        "bad.json",
        "{\"accelerometers\": [\n  {\"position\": [0,0]}]}",
    );
    let mut bad_layout = args("good.csv", &[]);
    bad_layout.splice(4..8, ["--layout".to_owned(), "bad.json".to_owned()]);
    input_error(
        &run_cli(&bad_layout),
        &["layout file `bad.json`, line 2, column"],
    );

    // option values
    for (extra, needles) in [
        (
            vec!["--cutoff", "150"],
            vec!["--cutoff", "below half of --rate", "100 Hz"],
        ),
        (
            vec!["--cutoff", "0"],
            vec!["'--cutoff <HZ>'", "must be in [1e-6, 10000000] Hz"],
        ),
        (vec!["--order", "9"], vec!["'--order <N>'", "from 1 to 8"]),
        (
            vec!["--gyro-error-bound", "-1e-3"],
            vec!["'--gyro-error-bound <RAD_S>'", "must be in [0, 100] rad/s"],
        ),
        (
            vec!["--max-period", "0.01"],
            vec!["--max-period", "at least four sample intervals", "0.02 s"],
        ),
        (
            vec!["--trust-periods", "9"],
            vec!["'--trust-periods <N>'", "from 1 to 8"],
        ),
        (
            vec!["--body-axes", "ned"],
            vec!["invalid value 'ned' for '--body-axes"],
        ),
        (
            vec!["--centripetal", "fast"],
            vec!["invalid value 'fast' for '--centripetal"],
        ),
        (
            vec!["--tangential", "gyro"],
            vec!["invalid value 'gyro' for '--tangential"],
        ),
        (
            vec!["--mode", "gyro-aided", "--accel-noise", "0"],
            vec!["'--accel-noise <SIGMA>'"],
        ),
    ] {
        input_error(&run_cli(&args("good.csv", &extra)), &needles);
    }
    for (rate, needle) in [
        ("0", "must be in [0.001, 10000000] Hz"),
        ("-5", "must be in"),
        ("nan", "not finite"),
    ] {
        let mut a = args("good.csv", &[]);
        a[3] = rate.into();
        input_error(&run_cli(&a), &["'--rate <HZ>'", needle]);
    }
    let mut a = args("good.csv", &[]);
    a[1] = "--lever-arm=1,2".into();
    input_error(&run_cli(&a), &["'--lever-arm <RX,RY,RZ>'", "found 2"]);
    let mut a = args("good.csv", &[]);
    a.remove(1);
    input_error(&run_cli(&a), &["--lever-arm"]);
    // contradictions: options the chosen methods would ignore, an array without a layout, a
    // layout that cannot serve the mode
    for (extra, needles) in [
        (
            vec!["--tangential", "differentiate"],
            vec!["--preset: only applies to --tangential array"],
        ),
        (
            vec!["--centripetal", "mechanical", "--cutoff", "1"],
            vec!["--cutoff: only applies to a filtering --centripetal"],
        ),
        (
            vec!["--centripetal", "mechanical", "--order", "4"],
            vec!["--order: only applies"],
        ),
        (
            vec!["--centripetal", "low-pass", "--gyro-error-bound", "0.001"],
            vec!["--gyro-error-bound: only applies to --centripetal threshold"],
        ),
        (
            vec!["--centripetal", "mechanical-low-pass", "--max-period", "5"],
            vec!["--max-period: only applies to --centripetal threshold"],
        ),
        (
            vec!["--centripetal", "low-pass", "--trust-periods", "3"],
            vec!["--trust-periods: only applies to --centripetal threshold"],
        ),
    ] {
        input_error(&run_cli(&args("good.csv", &extra)), &needles);
    }
    let no_layout: Vec<&str> = vec![
        "compensate",
        LEVER_ARM,
        "--rate",
        "200",
        "--input",
        "good.csv",
        "--output",
        "out.csv",
    ];
    for (extra, needles) in [
        (
            vec!["--tangential", "array"],
            vec!["--tangential: array needs a layout"],
        ),
        (
            vec!["--mode", "gyro-free"],
            vec!["--mode: only applies to --tangential array"],
        ),
        (
            vec!["--accel-noise", "0.001"],
            vec!["--accel-noise: only applies to --tangential array"],
        ),
    ] {
        let mut a = no_layout.clone();
        a.extend(extra);
        input_error(&leverarm(d, &a), &needles);
    }
    let mut c2 = args("good.csv", &["--mode", "gyro-free"]);
    c2[5] = "config2".into();
    input_error(&run_cli(&c2), &["not identifiable gyro-free"]);

    // no output (nor temporary file) was left by any of them
    let mut expect = before.clone();
    for f in [
        "bad.json",
        "empty.csv",
        "gap.csv",
        "inf.csv",
        "nan.csv",
        "noa.csv",
        "nofx.csv",
        "short.csv",
        "text.csv",
    ] {
        expect.push(f.to_owned());
    }
    expect.sort();
    assert_eq!(files(d), expect);
    // and an existing output is untouched by a failure
    write(d, "out.csv", "keep\n");
    input_error(&run_cli(&args("text.csv", &[])), &["line 30"]);
    assert_eq!(
        std::fs::read_to_string(d.join("out.csv")).unwrap(),
        "keep\n"
    );
    ok(&run_cli(&args("good.csv", &[])));
    assert!(
        std::fs::read_to_string(d.join("out.csv"))
            .unwrap()
            .starts_with(HEADER)
    );
}
