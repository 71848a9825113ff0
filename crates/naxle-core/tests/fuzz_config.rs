//! Fuzz target of scenario parsing, run as a bounded, reproducible proptest corpus run: CI runs
//! it with `cargo test --release` at the default case counts (a few seconds), and
//! `NAXLE_FUZZ_CASES=100000 cargo test --release -p naxle-core --test fuzz_config` runs longer
//! (`NAXLE_FUZZ_SEED=<n>` picks another seed; the default seed is fixed).
//!
//! The corpus: every scenario preset written out as TOML and as JSON, and the scenario files of
//! `examples/`. Three kinds of mutants:
//!
//! - TOML text: numbers replaced by huge, negative, tiny, NaN, infinite, out-of-range values or
//!   by values of another type, strings replaced (empty, unknown names, long, paths), values of
//!   known keys replaced (long arrays, nested arrays, tables), lines deleted or duplicated,
//!   tables duplicated, hostile lines inserted (deep nesting, unknown keys, grids, initial
//!   states), random characters, truncation;
//! - JSON values: a leaf replaced by a hostile value, a key removed or added, an array shortened
//!   or lengthened, a known path set — then parsed from JSON text, from the value (as sweeps do)
//!   and from the value written as TOML;
//! - sweeps: overrides (`apply_override`, `prepare_sweep`) of random paths with hostile values,
//!   and grids of hostile sizes.
//!
//! Each is parsed and, when it parses, built (`ScenarioConfig::build` validates every part and
//! builds the model, the world, the torque schedule and the initial state). Each step must give
//! `Ok` or an error with a message — never panic, never take more than a few seconds.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use naxle_core::sweep::{apply_override, grid, grid_size, prepare_sweep, MAX_SWEEP_RUNS};
use naxle_core::{NaxleError, ScenarioConfig, SCENARIO_PRESETS};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError};
use serde_json::{json, Value};

// ---------------------------------------------------------------------------------------------
// Settings.

/// `NAXLE_FUZZ_CASES` when set, else `default`.
fn cases(default: u32) -> u32 {
    std::env::var("NAXLE_FUZZ_CASES")
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(default)
}

/// `NAXLE_FUZZ_SEED` when set, else a fixed seed: CI runs the same cases every time.
fn seed() -> u64 {
    std::env::var("NAXLE_FUZZ_SEED")
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or(0x006e_6178_6c65_3133)
}

fn config(default_cases: u32) -> Config {
    Config {
        cases: cases(default_cases),
        rng_seed: RngSeed::Fixed(seed()),
        failure_persistence: None,
        max_shrink_iters: 2048,
        ..Config::default()
    }
}

/// The longest one mutant may take to parse and build (a build takes well under a millisecond;
/// this only catches a hang or a size that was allocated instead of refused).
const SLOW: Duration = Duration::from_secs(5);

// ---------------------------------------------------------------------------------------------
// The corpus.

struct Corpus {
    /// `(name, TOML text)`.
    toml: Vec<(String, String)>,
    /// `(name, configuration as JSON)`.
    json: Vec<(String, Value)>,
}

fn examples() -> Vec<PathBuf> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut files = Vec::new();
    for dir in [
        "examples",
        "examples/paper_v1",
        "examples/paper_sensitivity",
        "docs/terrain",
    ] {
        if let Ok(entries) = std::fs::read_dir(root.join(dir)) {
            for e in entries.flatten() {
                let path = e.path();
                if path.extension().is_some_and(|x| x == "toml") {
                    files.push(path);
                }
            }
        }
    }
    files.sort();
    files
}

fn corpus() -> &'static Corpus {
    static CORPUS: OnceLock<Corpus> = OnceLock::new();
    CORPUS.get_or_init(|| {
        let mut toml_texts = Vec::new();
        let mut json_values = Vec::new();
        for (name, _) in SCENARIO_PRESETS {
            let mut config = ScenarioConfig::preset(name).unwrap();
            // An initial state, so that mutants reach the equilibrium too.
            if name == &"paper-case1" {
                config.initial = Some(naxle_core::scenario::InitialState::default());
            }
            toml_texts.push((name.to_string(), toml::to_string(&config).unwrap()));
            json_values.push((name.to_string(), serde_json::to_value(&config).unwrap()));
        }
        for path in examples() {
            let text = std::fs::read_to_string(&path).unwrap();
            // Sweep files and other non-scenarios are not part of the corpus.
            if ScenarioConfig::from_toml_str(&text, "example").is_ok() {
                let name = path.file_name().unwrap().to_string_lossy().into_owned();
                toml_texts.push((name, text));
            }
        }
        assert!(
            toml_texts.len() > SCENARIO_PRESETS.len(),
            "no example found"
        );
        Corpus {
            toml: toml_texts,
            json: json_values,
        }
    })
}

// ---------------------------------------------------------------------------------------------
// The checks.

fn message_of(e: &NaxleError) -> Result<(), String> {
    if e.to_string().trim().is_empty() {
        Err(format!("an error without a message: {e:?}"))
    } else {
        Ok(())
    }
}

/// Builds a configuration that parsed.
fn build(config: &ScenarioConfig) -> Result<(), String> {
    match config.build() {
        Ok(sc) => {
            std::hint::black_box(sc.model.n_wheels);
            Ok(())
        }
        Err(e) => message_of(&e),
    }
}

/// Parses (and builds) with `parse`, timed.
fn parse_and_build(
    parse: impl FnOnce() -> naxle_core::Result<ScenarioConfig>,
) -> Result<(), String> {
    let start = Instant::now();
    match parse() {
        Ok(config) => build(&config)?,
        Err(e) => message_of(&e)?,
    }
    let elapsed = start.elapsed();
    if elapsed > SLOW {
        return Err(format!("took {elapsed:?}"));
    }
    Ok(())
}

fn toml_case(text: &str) -> Result<(), TestCaseError> {
    parse_and_build(|| ScenarioConfig::from_toml_str(text, "fuzz.toml"))
        .map_err(TestCaseError::fail)
}

/// A JSON configuration through every way one is read: JSON text, the value itself (sweeps),
/// and the value written as TOML (when TOML can hold it: no `null`, no mixed arrays).
fn json_case(value: &Value) -> Result<(), TestCaseError> {
    let text = value.to_string();
    parse_and_build(|| ScenarioConfig::from_json_str(&text, "fuzz.json"))
        .map_err(TestCaseError::fail)?;
    parse_and_build(|| {
        serde_json::from_value::<ScenarioConfig>(value.clone()).map_err(|e| NaxleError::Parse {
            source_name: "fuzz value".into(),
            message: e.to_string(),
        })
    })
    .map_err(TestCaseError::fail)?;
    if let Ok(text) = toml::to_string(value) {
        toml_case(&text)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// TOML text mutations.

const NUMBERS: &[&str] = &[
    "0",
    "-0.0",
    "-1",
    "1",
    "2",
    "0.5",
    "1e308",
    "-1e308",
    "1e309",
    "nan",
    "+inf",
    "-inf",
    "5e-324",
    "1e-300",
    "9223372036854775807",
    "-9223372036854775808",
    "99999999999999999999",
    "1e9",
    "1000000000",
    "1e15",
    "0x7fffffff",
    "\"1.0\"",
    "[]",
    "[1.0, 2.0]",
    "{}",
    "true",
];

fn strings() -> &'static [String] {
    static STRINGS: OnceLock<Vec<String>> = OnceLock::new();
    STRINGS.get_or_init(|| {
        [
            "\"\"",
            "\"x\"",
            "\"paper\"",
            "\"paper_stiff\"",
            "\"six_wheel\"",
            "\"ice\"",
            "\"rk4\"",
            "\"rk45\"",
            "\"grid\"",
            "\"rigid\"",
            "\"mount\"",
            "\"missing.csv\"",
            "\"../../../../nonexistent/x.npy\"",
            "\"é\\u0000\"",
            "1.0",
            "[\"a\"]",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([format!("\"{}\"", "a".repeat(100_000))])
        .collect()
    })
}

/// Keys whose values [`TextEdit::Value`] replaces.
const KEYS: &[&str] = &[
    "axles",
    "half_width",
    "wheel_radius",
    "mass",
    "inertia",
    "stiffness",
    "damping",
    "installed_length",
    "free_length",
    "gravity",
    "mount_z",
    "suspension",
    "traction_point",
    "t_end",
    "dt_out",
    "dt",
    "rtol",
    "atol",
    "max_steps",
    "h0",
    "h_max",
    "method",
    "surface",
    "robot",
    "torque",
    "schedule",
    "preset",
    "model",
    "kind",
    "slope",
    "amplitude",
    "wavelength",
    "width",
    "radius",
    "spacing",
    "heights",
];

fn values() -> &'static [String] {
    static VALUES: OnceLock<Vec<String>> = OnceLock::new();
    VALUES.get_or_init(|| {
        let list = |n: usize, x: &str| format!("[{}]", vec![x; n].join(", "));
        let mut v: Vec<String> = [
            "[]",
            "[[]]",
            "[0.0]",
            "[1e308, -1e308]",
            "[nan, inf]",
            "[\"a\", 1]",
            "{}",
            "{ preset = \"paper\", schedule = [] }",
            "[[0.0, []]]",
            "[[0.0, [1e308, 1e308, 1e308, 1e308]]]",
            "[[nan, [0.1, 0.1, 0.1, 0.1]]]",
            "[[1.0, [0.1, 0.1, 0.1, 0.1]], [0.0, [0.1, 0.1, 0.1, 0.1]]]",
            "[[0.0, 0.0], [0.0, 0.0]]",
            "[[0.0, 0.0], [0.0]]",
            "[1e-300, 1e-300]",
            "[0.0, 0.0]",
            "0",
            "-1",
            "1e308",
            "nan",
            "\"x\"",
            "true",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        // Long lists: many axles (with a per-wheel list that does not match), long schedules,
        // large grids.
        v.push(list(500, "0.1"));
        v.push(list(3, "0.1"));
        v.push(format!(
            "[{}]",
            (0..2000)
                .map(|i| format!("[{}.0, [0.1, 0.1, 0.1, 0.1]]", i))
                .collect::<Vec<_>>()
                .join(", ")
        ));
        v.push(format!("[{}]", vec![list(200, "0.0"); 200].join(", ")));
        v.push(format!("{}0{}", "[".repeat(200), "]".repeat(200)));
        v
    })
}

fn lines() -> &'static [String] {
    static LINES: OnceLock<Vec<String>> = OnceLock::new();
    LINES.get_or_init(|| {
        let mut v: Vec<String> = [
            "x = 1",
            "[robot]",
            "[solver]",
            "[initial]",
            "[[terrain]]",
            "robot = \"paper\"",
            "t_end = 1e300",
            "[initial]\nx = 1e308\nyaw = nan",
            "[initial]\nq = [1e308]\nv = [0.0]",
            "[initial]\nq = []",
            "[[terrain]]\nkind = \"grid\"\nspacing = [1e-300, 1e-300]\nheights = [[0.0, 0.0], [0.0, 0.0]]",
            "[[terrain]]\nkind = \"grid\"\nspacing = [0.1, 0.1]\norigin = [1e308, -1e308]\nheights = [[1e308, -1e308], [0.0, 0.0]]",
            "[[terrain]]\nkind = \"grid\"\nspacing = [0.1, 0.1]\nfile = \"missing.csv\"",
            "[[terrain]]\nkind = \"grid\"\nspacing = [0.1, 0.1]",
            "[[terrain]]\nkind = \"waves\"\namplitude = 1e308\nwavelength = 5e-324",
            "[[terrain]]\nkind = \"ridge\"\nposition = 0.0\nwidth = 0.0\nheight = 1.0",
            "[[terrain]]\nkind = \"bump\"\ncenter = [0.0, 0.0]\nradius = 1e-320\nheight = 1e300",
            "[[terrain]]\nkind = \"plane\"\nslope = [1e308, 1e308]",
            "[[terrain]]\nkind = \"flat\"",
            "[[terrain]]\nkind = \"volcano\"",
            "[surface]\npreset = \"ice\"\nmodel = \"dugoff\"",
            "[surface]\nmodel = \"magic_formula\"\nmu = nan",
            "[torque]\npreset = \"paper\"\nschedule = []",
            "[solver]\nmethod = \"rk4\"\ndt = 5e-324",
            "[solver]\nmax_steps = 18446744073709551615",
            "[solver]\nh0 = -1.0\nh_max = 0.0",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        v.push(format!("a = {}{}", "[".repeat(2000), "]".repeat(2000)));
        v.push(format!("a = {}1{}", "{ b = ".repeat(500), " }".repeat(500)));
        v.push(format!("{} = 1", vec!["a"; 2000].join(".")));
        v.push(format!("[{}]", vec!["a"; 2000].join(".")));
        v.push(format!("s = \"{}\"", "x".repeat(200_000)));
        v.push(format!(
            "[[terrain]]\nkind = \"grid\"\nspacing = [0.1, 0.1]\nheights = [{}]",
            vec![format!("[{}]", vec!["0.0"; 300].join(", ")); 300].join(", ")
        ));
        v
    })
}

#[derive(Clone, Debug)]
enum TextEdit {
    /// Replaces the `index`-th number.
    Number {
        index: u16,
        with: usize,
    },
    /// Replaces the `index`-th string.
    Str {
        index: u16,
        with: usize,
    },
    /// Replaces the value of the first line setting `key`.
    Value {
        key: usize,
        with: usize,
    },
    DeleteLine {
        index: u16,
    },
    DuplicateLine {
        index: u16,
    },
    /// Duplicates the `index`-th table (its header and its lines).
    DuplicateTable {
        index: u16,
    },
    InsertLine {
        index: u16,
        line: usize,
    },
    /// Random characters at a random place.
    Chars {
        at: u32,
        text: String,
    },
    Truncate {
        at: u32,
    },
}

fn text_edit() -> impl Strategy<Value = TextEdit> {
    prop_oneof![
        6 => (any::<u16>(), 0..NUMBERS.len()).prop_map(|(index, with)| TextEdit::Number { index, with }),
        2 => (any::<u16>(), 0..strings().len()).prop_map(|(index, with)| TextEdit::Str { index, with }),
        4 => (0..KEYS.len(), 0..values().len()).prop_map(|(key, with)| TextEdit::Value { key, with }),
        2 => any::<u16>().prop_map(|index| TextEdit::DeleteLine { index }),
        1 => any::<u16>().prop_map(|index| TextEdit::DuplicateLine { index }),
        1 => any::<u16>().prop_map(|index| TextEdit::DuplicateTable { index }),
        3 => (any::<u16>(), 0..lines().len()).prop_map(|(index, line)| TextEdit::InsertLine { index, line }),
        1 => (any::<u32>(), "[ -~]{1,8}|[\\[\\]{}=\",.\n]{1,4}|\\PC{1,3}")
            .prop_map(|(at, text)| TextEdit::Chars { at, text }),
        1 => any::<u32>().prop_map(|at| TextEdit::Truncate { at }),
    ]
}

/// Byte ranges of the numbers (outside strings and comments, not part of a key such as `h0`) or
/// of the strings of a TOML text.
fn tokens(text: &str, numbers: bool) -> Vec<(usize, usize)> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'#' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'"' => {
                let start = i;
                i += 1;
                while i < b.len() && b[i] != b'"' && b[i] != b'\n' {
                    i += if b[i] == b'\\' { 2 } else { 1 };
                }
                i = (i + 1).min(b.len());
                if !numbers {
                    out.push((start, i));
                }
                continue;
            }
            c if numbers
                && (c.is_ascii_digit()
                    || ((c == b'-' || c == b'+')
                        && b.get(i + 1).is_some_and(u8::is_ascii_digit)))
                && !(i > 0 && (b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_')) =>
            {
                let start = i;
                i += 1;
                while i < b.len()
                    && matches!(b[i], b'0'..=b'9' | b'.' | b'e' | b'E' | b'+' | b'-' | b'_')
                {
                    i += 1;
                }
                out.push((start, i));
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    out
}

fn replace_token(text: &mut String, numbers: bool, index: u16, with: &str) {
    let found = tokens(text, numbers);
    if !found.is_empty() {
        let (a, b) = found[index as usize % found.len()];
        text.replace_range(a..b, with);
    }
}

/// Index of the line a position picks, among `n`.
fn line_at(index: u16, n: usize) -> usize {
    if n == 0 {
        0
    } else {
        index as usize % n
    }
}

/// The largest char boundary at or before `at`.
fn boundary(text: &str, at: usize) -> usize {
    let mut at = at.min(text.len());
    while !text.is_char_boundary(at) {
        at -= 1;
    }
    at
}

fn apply_text(text: &mut String, e: &TextEdit) {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let n = lines.len();
    match e {
        TextEdit::Number { index, with } => {
            return replace_token(text, true, *index, NUMBERS[*with])
        }
        TextEdit::Str { index, with } => {
            return replace_token(text, false, *index, &strings()[*with]);
        }
        TextEdit::Value { key, with } => {
            let prefix = format!("{} =", KEYS[*key]);
            if let Some(line) = lines
                .iter_mut()
                .find(|l| l.trim_start().starts_with(&prefix))
            {
                *line = format!("{prefix} {}", values()[*with]);
            }
        }
        TextEdit::DeleteLine { index } => {
            if n > 0 {
                lines.remove(line_at(*index, n));
            }
        }
        TextEdit::DuplicateLine { index } => {
            if n > 0 {
                let i = line_at(*index, n);
                let copy = lines[i].clone();
                lines.insert(i, copy);
            }
        }
        TextEdit::DuplicateTable { index } => {
            let headers: Vec<usize> = (0..n)
                .filter(|&i| lines[i].trim_start().starts_with('['))
                .collect();
            if !headers.is_empty() {
                let start = headers[*index as usize % headers.len()];
                let end = (start + 1..n)
                    .find(|&i| lines[i].trim_start().starts_with('['))
                    .unwrap_or(n);
                let copy: Vec<String> = lines[start..end].to_vec();
                lines.extend(copy);
            }
        }
        TextEdit::InsertLine { index, line } => {
            let i = if n == 0 { 0 } else { *index as usize % (n + 1) };
            lines.insert(i, lines_at(*line));
        }
        TextEdit::Chars { at, text: chars } => {
            let at = boundary(text, *at as usize % (text.len() + 1));
            text.insert_str(at, chars);
            return;
        }
        TextEdit::Truncate { at } => {
            let at = boundary(text, *at as usize % (text.len() + 1));
            text.truncate(at);
            return;
        }
    }
    *text = lines.join("\n");
    text.push('\n');
}

fn lines_at(i: usize) -> String {
    lines()[i].clone()
}

// ---------------------------------------------------------------------------------------------
// JSON value mutations.

/// Hostile JSON values.
fn hostile_value() -> impl Strategy<Value = Value> {
    prop_oneof![
        4 => prop::sample::select(vec![
            Value::Null,
            json!(-1),
            json!(0),
            json!(1),
            json!(2),
            json!(0.5),
            json!(1e308),
            json!(-1e308),
            json!(5e-324),
            json!(1e-300),
            json!(i64::MIN),
            json!(u64::MAX),
            json!(1u64 << 40),
            json!(1e9),
            json!(""),
            json!("x"),
            json!("paper"),
            json!("ice"),
            json!("rk4"),
            json!("grid"),
            json!(true),
            json!([]),
            json!({}),
            json!([[]]),
            json!(["x"]),
            json!([1, 2, 3]),
            json!([0.1, 0.1, 0.1, 0.1]),
            json!({"x": 1}),
            json!({"preset": "paper"}),
            json!({"schedule": [[0.0, [0.1, 0.1, 0.1, 0.1]]]}),
            json!({"kind": "grid", "spacing": [0.1, 0.1], "heights": [[0.0, 0.0], [0.0, 0.0]]}),
            json!({"kind": "bump", "center": [0.0, 0.0], "radius": 0.0, "height": 1.0}),
            json!({"q": [0.0], "v": [0.0]}),
            Value::String("é".repeat(10_000)),
            Value::Array(vec![json!(0.1); 1000]),
            Value::Array(vec![json!([0.0, [0.1, 0.1, 0.1, 0.1]]); 1000]),
            serde_json::from_str(&format!("{}0{}", "[".repeat(100), "]".repeat(100))).unwrap(),
        ]),
        1 => any::<f64>().prop_map(|x| json!(x)),
        1 => any::<i64>().prop_map(|x| json!(x)),
        1 => "[a-z_]{0,10}".prop_map(Value::String),
    ]
}

/// Known paths of a scenario configuration, and some that are not.
const PATHS: &[&str] = &[
    "robot",
    "robot.axles",
    "robot.axles.0",
    "robot.half_width",
    "robot.wheel_radius",
    "robot.gravity",
    "robot.suspension",
    "robot.traction_point",
    "robot.body.mass",
    "robot.body.inertia",
    "robot.wheel.mass",
    "robot.motor.stiffness",
    "robot.motor.backlash",
    "robot.particle.mass",
    "robot.upper.stiffness",
    "robot.upper.installed_length",
    "robot.lower.free_length",
    "surface",
    "surface.preset",
    "surface.model",
    "surface.mu",
    "terrain",
    "terrain.0",
    "torque",
    "torque.schedule",
    "torque.preset",
    "solver",
    "solver.method",
    "solver.dt_out",
    "solver.dt",
    "solver.rtol",
    "solver.max_steps",
    "solver.h0",
    "t_end",
    "initial",
    "initial.x",
    "initial.q",
    "initial.v",
    "base_dir",
    "nonexistent",
    "robot.nonexistent",
];

#[derive(Clone, Debug)]
enum JsonEdit {
    /// Replaces the `leaf`-th leaf.
    Leaf { leaf: u16, value: Value },
    /// Removes a key of the `node`-th object.
    RemoveKey { node: u16, key: u16 },
    /// Adds a key to the `node`-th object.
    AddKey {
        node: u16,
        key: String,
        value: Value,
    },
    /// Keeps the first `keep` entries of the `node`-th array.
    Shorten { node: u16, keep: u8 },
    /// Repeats the `node`-th array's entries `times` times.
    Lengthen { node: u16, times: u8 },
    /// Sets a path (creating tables on the way).
    Set { path: usize, value: Value },
}

fn json_edit() -> impl Strategy<Value = JsonEdit> {
    prop_oneof![
        4 => (any::<u16>(), hostile_value()).prop_map(|(leaf, value)| JsonEdit::Leaf { leaf, value }),
        2 => (any::<u16>(), any::<u16>()).prop_map(|(node, key)| JsonEdit::RemoveKey { node, key }),
        1 => (any::<u16>(), "[a-z_]{1,8}", hostile_value())
            .prop_map(|(node, key, value)| JsonEdit::AddKey { node, key, value }),
        1 => (any::<u16>(), 0u8..4).prop_map(|(node, keep)| JsonEdit::Shorten { node, keep }),
        2 => (any::<u16>(), 2u8..6).prop_map(|(node, times)| JsonEdit::Lengthen { node, times }),
        4 => (0..PATHS.len(), hostile_value()).prop_map(|(path, value)| JsonEdit::Set { path, value }),
    ]
}

#[derive(Clone, Copy)]
enum Kind {
    Leaf,
    Object,
    Array,
}

impl Kind {
    fn matches(self, v: &Value) -> bool {
        match self {
            Kind::Leaf => !(v.is_array() || v.is_object()),
            Kind::Object => v.is_object(),
            Kind::Array => v.is_array(),
        }
    }
}

fn count(v: &Value, kind: Kind) -> usize {
    kind.matches(v) as usize
        + match v {
            Value::Array(items) => items.iter().map(|x| count(x, kind)).sum(),
            Value::Object(map) => map.values().map(|x| count(x, kind)).sum(),
            _ => 0,
        }
}

fn nth<'a>(v: &'a mut Value, kind: Kind, k: &mut usize) -> Option<&'a mut Value> {
    if kind.matches(v) {
        if *k == 0 {
            return Some(v);
        }
        *k -= 1;
    }
    match v {
        Value::Array(items) => items.iter_mut().find_map(|x| nth(x, kind, k)),
        Value::Object(map) => map.values_mut().find_map(|x| nth(x, kind, k)),
        _ => None,
    }
}

fn node(v: &mut Value, kind: Kind, index: u16) -> Option<&mut Value> {
    let n = count(v, kind);
    if n == 0 {
        return None;
    }
    let mut k = index as usize % n;
    nth(v, kind, &mut k)
}

fn set_path(v: &mut Value, path: &str, value: Value) {
    let mut node = v;
    let segments: Vec<&str> = path.split('.').collect();
    for (i, seg) in segments.iter().enumerate() {
        let last = i + 1 == segments.len();
        node = match node {
            Value::Object(map) => {
                if last {
                    map.insert(seg.to_string(), value);
                    return;
                }
                map.entry(seg.to_string()).or_insert_with(|| json!({}))
            }
            Value::Array(items) => match seg.parse::<usize>().ok().filter(|&k| k < items.len()) {
                Some(k) if last => {
                    items[k] = value;
                    return;
                }
                Some(k) => &mut items[k],
                None => return,
            },
            _ => return,
        };
    }
}

fn apply_json(v: &mut Value, e: &JsonEdit) {
    match e {
        JsonEdit::Leaf { leaf, value } => {
            if let Some(x) = node(v, Kind::Leaf, *leaf) {
                *x = value.clone();
            }
        }
        JsonEdit::RemoveKey { node: i, key } => {
            if let Some(Value::Object(map)) = node(v, Kind::Object, *i) {
                if let Some(k) = map.keys().nth(*key as usize % map.len().max(1)).cloned() {
                    map.remove(&k);
                }
            }
        }
        JsonEdit::AddKey {
            node: i,
            key,
            value,
        } => {
            if let Some(Value::Object(map)) = node(v, Kind::Object, *i) {
                map.insert(key.clone(), value.clone());
            }
        }
        JsonEdit::Shorten { node: i, keep } => {
            if let Some(Value::Array(items)) = node(v, Kind::Array, *i) {
                items.truncate(*keep as usize);
            }
        }
        JsonEdit::Lengthen { node: i, times } => {
            if let Some(Value::Array(items)) = node(v, Kind::Array, *i) {
                let copy = items.clone();
                for _ in 1..*times {
                    items.extend(copy.iter().cloned());
                }
            }
        }
        JsonEdit::Set { path, value } => set_path(v, PATHS[*path], value.clone()),
    }
}

// ---------------------------------------------------------------------------------------------
// The targets.

#[test]
fn the_corpus_parses_and_builds() {
    for (name, text) in &corpus().toml {
        let config =
            ScenarioConfig::from_toml_str(text, name).unwrap_or_else(|e| panic!("{name}: {e}"));
        config.build().unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    for (name, value) in &corpus().json {
        let config: ScenarioConfig =
            serde_json::from_value(value.clone()).unwrap_or_else(|e| panic!("{name}: {e}"));
        config.build().unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

proptest! {
    #![proptest_config(config(5000))]

    /// Text mutations of the TOML corpus.
    #[test]
    fn mutated_toml_is_parsed_or_refused(
        file in any::<prop::sample::Index>(),
        edits in prop::collection::vec(text_edit(), 1..5),
    ) {
        let (_, good) = file.get(&corpus().toml);
        let mut text = good.clone();
        for e in &edits {
            apply_text(&mut text, e);
        }
        toml_case(&text)?;
    }
}

proptest! {
    #![proptest_config(config(3000))]

    /// Structured mutations of the JSON corpus, read as JSON text, as a value and as TOML.
    #[test]
    fn mutated_json_is_parsed_or_refused(
        file in any::<prop::sample::Index>(),
        edits in prop::collection::vec(json_edit(), 1..5),
    ) {
        let (_, good) = file.get(&corpus().json);
        let mut value = good.clone();
        for e in &edits {
            apply_json(&mut value, e);
        }
        json_case(&value)?;
    }
}

proptest! {
    #![proptest_config(config(2000))]

    /// Sweep overrides of random paths with hostile values, as `naxle sweep` and
    /// `naxle.sweep` apply them; then the configurations they give are parsed and built.
    #[test]
    fn sweep_overrides_are_applied_or_refused(
        file in any::<prop::sample::Index>(),
        overrides in prop::collection::vec(
            (prop_oneof![
                4 => (0..PATHS.len()).prop_map(|i| PATHS[i].to_string()),
                1 => "[a-z_.0-9]{0,16}",
            ], hostile_value()),
            1..4,
        ),
    ) {
        let (_, base) = file.get(&corpus().json);
        let start = Instant::now();
        let mut config = base.clone();
        for (path, value) in &overrides {
            match apply_override(&mut config, path, value.clone()) {
                Ok(()) => {}
                Err(e) => {
                    message_of(&e).map_err(TestCaseError::fail)?;
                    return Ok(());
                }
            }
        }
        json_case(&config)?;
        // The same overrides as a one-run sweep.
        let axes: Vec<(String, Vec<Value>)> = overrides
            .iter()
            .map(|(p, v)| (p.clone(), vec![v.clone()]))
            .collect();
        match grid(axes).and_then(|variations| prepare_sweep(base, &variations)) {
            Ok(configs) => {
                for c in &configs {
                    json_case(c)?;
                }
            }
            Err(e) => message_of(&e).map_err(TestCaseError::fail)?,
        }
        prop_assert!(start.elapsed() < SLOW, "took {:?}", start.elapsed());
    }
}

/// Grids whose product is over the limit, or overflows, are refused before anything is
/// allocated for them.
#[test]
fn sweep_grids_over_the_limit_are_refused() {
    let axis = |n: usize| ("t_end".to_string(), vec![json!(1.0); n]);
    for axes in [
        vec![axis(1001), axis(1000)],
        vec![axis(100); 6],
        vec![axis(1 << 16); 5],
    ] {
        let start = Instant::now();
        let e = grid(axes.clone()).unwrap_err();
        message_of(&e).unwrap();
        assert!(grid_size(&axes).is_err());
        assert!(start.elapsed() < SLOW);
    }
    assert_eq!(
        grid_size(&[axis(1000), axis(1000)]).unwrap(),
        MAX_SWEEP_RUNS
    );
}

/// Sizes that come from the configuration: many axles, long schedules, large inline grids; each
/// is built (or refused) in bounded time.
#[test]
fn large_configurations_are_built_or_refused_quickly() {
    let base = serde_json::to_value(ScenarioConfig::preset("paper-case1").unwrap()).unwrap();
    let mut cases: Vec<(String, Value)> = Vec::new();
    for n in [50usize, 500, 5000] {
        let mut c = base.clone();
        let axles: Vec<f64> = (0..n).map(|i| 0.5 - i as f64 / n as f64).collect();
        set_path(&mut c, "robot.axles", json!(axles));
        set_path(
            &mut c,
            "torque",
            json!({"schedule": [[0.0, vec![0.1; 2 * n]]]}),
        );
        cases.push((format!("{n} axles"), c.clone()));
        set_path(&mut c, "initial", json!({"x": 0.0}));
        cases.push((format!("{n} axles, equilibrium"), c));
    }
    let mut c = base.clone();
    let schedule: Vec<Value> = (0..100_000)
        .map(|i| json!([i as f64 * 1e-3, [0.1, 0.1, 0.1, 0.1]]))
        .collect();
    set_path(&mut c, "torque", json!({ "schedule": schedule }));
    cases.push(("a schedule of 100 000 breakpoints".into(), c));
    let mut c = base.clone();
    let row = vec![0.0; 1000];
    set_path(
        &mut c,
        "terrain",
        json!([{"kind": "grid", "spacing": [0.01, 0.01], "heights": vec![row; 1000]}]),
    );
    cases.push(("a grid of 10⁶ heights".into(), c));
    for (what, value) in &cases {
        let start = Instant::now();
        let parsed: ScenarioConfig = serde_json::from_value(value.clone()).unwrap();
        build(&parsed).unwrap_or_else(|e| panic!("{what}: {e}"));
        let elapsed = start.elapsed();
        assert!(elapsed < SLOW, "{what}: {elapsed:?}");
    }
}
