//! `lantern eval`: the table's filter seed (`--table-seed`) and the convergence seeds after it.

use std::path::PathBuf;
use std::process::Command;

use serde_json::Value;

/// Runs `lantern eval` on the short walk without priors at 60 particles and returns its eval.json.
fn eval(name: &str, seeds: &str, table_seed: &str) -> Value {
    let out = std::env::temp_dir().join(format!("lantern-eval-test-{}-{name}", std::process::id()));
    let run = Command::new(env!("CARGO_BIN_EXE_lantern"))
        .args([
            "eval",
            "--walk",
            "short",
            "--particles",
            "60",
            "--no-prior",
            "--seeds",
            seeds,
        ])
        .args(["--table-seed", table_seed, "--out"])
        .arg(&out)
        .output()
        .expect("lantern runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let json: PathBuf = out.join("eval.json");
    let tables: Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let _ = std::fs::remove_dir_all(&out);
    tables[0].clone()
}

/// Mean error of each seed of the first sensor's no-prior convergence row.
fn seed_errors(table: &Value) -> Vec<f64> {
    let row = table["convergence"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["sensor"] == "1 (mtw)" && c["column"] == "no prior")
        .expect("a convergence row for sensor 1 without prior");
    row["mean_errors"]
        .as_array()
        .unwrap()
        .iter()
        .map(|e| e.as_f64().unwrap())
        .collect()
}

#[test]
fn the_table_seed_picks_the_table_run_and_the_convergence_seeds_follow_it() {
    let from_1 = eval("from1", "3", "1");
    let from_2 = eval("from2", "2", "2");
    let (seeds_1, seeds_2) = (seed_errors(&from_1), seed_errors(&from_2));
    assert_eq!(seeds_1.len(), 3);
    // Seeds 2 and 3 are the same runs either way.
    assert_eq!(seeds_2, seeds_1[1..]);
    // The table's non-real-time cell of sensor 1 is its seed's run: seed 1, then seed 2.
    let table_cell = |t: &Value| t["rows"][0]["cells"][1]["mean"].as_f64().unwrap();
    assert_eq!(table_cell(&from_1), seeds_1[0]);
    assert_eq!(table_cell(&from_2), seeds_1[1]);
    assert_ne!(seeds_1[0], seeds_1[1], "two seeds, two runs");
    assert_eq!(
        (from_1["table_seed"].as_u64(), from_2["table_seed"].as_u64()),
        (Some(1), Some(2))
    );
}

/// `lantern eval --suite 1` on the tuning set's first building, CI-sized (300 particles, a walk
/// planned at four minutes): both conditions, six sensors, right floors, errors in metres, pictures.
#[test]
fn the_suite_runs_six_sensors_in_both_conditions_and_keeps_fixes_on_the_right_floor() {
    let out = std::env::temp_dir().join(format!("lantern-eval-suite-{}", std::process::id()));
    let run = Command::new(env!("CARGO_BIN_EXE_lantern"))
        .args(["eval", "--suite", "1", "--suite-set", "tuning", "--particles", "300"])
        .args(["--suite-minutes", "4", "--out"])
        .arg(&out)
        .output()
        .expect("lantern runs");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let report: Value = serde_json::from_str(&std::fs::read_to_string(out.join("suite.json")).unwrap()).unwrap();
    let tables = report["tables"].as_array().unwrap();
    let conditions: Vec<&str> = tables.iter().map(|t| t["condition"].as_str().unwrap()).collect();
    assert_eq!(conditions, ["known plan", "no prior", "no prior, in the start's frame"]);
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(
        runs.len(),
        18,
        "six sensors, two conditions (no prior measured twice), one seed"
    );
    let building = &report["buildings"][0];
    let minutes = building["minutes"].as_f64().unwrap();
    // Every level is visited first, so a short planned walk may last longer than planned.
    assert!((3.5..16.0).contains(&minutes), "{minutes} min");
    let mut errors = Vec::new();
    for r in runs {
        let fixes = r["fixes"].as_u64().unwrap() as f64;
        assert!(fixes >= 60.0 * minutes - 2.0, "one fix per message: {fixes}");
        let e = r["start_error_deg"].as_f64().unwrap();
        assert!(e.abs() <= 20.0, "start error {e} deg");
        errors.push(e);
    }
    // Each sensor and seed draws its own start error; every condition gets the same one.
    errors.dedup();
    assert_eq!(errors.len(), 6, "{errors:?}");
    for t in tables {
        assert_eq!(t["rows"].as_array().unwrap().len(), 6);
        let all = &t["all"];
        // The building's levels in both conditions: the floor is right nearly everywhere.
        let right = all["right_floor_pct"].as_f64().unwrap();
        assert!(right >= 98.0, "{}: right floor {right:.2} %", t["condition"]);
        let diverged = all["diverged"].as_u64().unwrap();
        assert!(diverged <= 6);
    }
    // Without a prior the smoothed path stays within metres of the truth on a four-minute walk.
    let none = &tables[1]["all"];
    let (rt, nrt) = (none["rt_mean"].as_f64().unwrap(), none["nrt_mean"].as_f64().unwrap());
    assert!(
        rt > 0.05 && rt < 6.0 && nrt < 6.0,
        "no prior: RT {rt:.2} m, non-RT {nrt:.2} m"
    );
    let levels = building["summary"].as_str().unwrap().to_string();
    for condition in ["plan", "none"] {
        assert!(out.join(format!("suite_1_{condition}_level0.png")).exists(), "{levels}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn bad_suite_arguments_are_named_in_the_error() {
    for (args, says) in [
        (vec!["--suite", "0"], "--suite 0"),
        (vec!["--suite", "1", "--suite-minutes", "NaN"], "--suite-minutes NaN"),
        (vec!["--suite", "1", "--suite-seeds", "0"], "--suite-seeds 0"),
    ] {
        let run = Command::new(env!("CARGO_BIN_EXE_lantern"))
            .arg("eval")
            .args(&args)
            .args(["--out", std::env::temp_dir().to_str().unwrap()])
            .output()
            .expect("lantern runs");
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success() && stderr.contains(says), "{args:?}: {stderr}");
    }
}
