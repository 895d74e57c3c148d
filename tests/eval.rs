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
