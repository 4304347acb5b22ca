//! The generated Rust module and C header compile, run, and predict what
//! the in-library f32 copy predicts.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stdout)]

use phalanx_learn::{Dataset, LevenbergMarquardt, Regressor, Split, Trainer};
use std::path::PathBuf;
use std::process::Command;

fn trained() -> (Regressor, Vec<[f32; 2]>) {
    let rows: Vec<[f64; 5]> = (0..25)
        .map(|k| {
            let (u, v) = ((k % 5) as f64, (k / 5) as f64);
            [
                300.0 + 20.0 * u,
                250.0 + 15.0 * v,
                10.0 * u + 3.0 * v,
                (u * v).sqrt() * 20.0,
                90.0 - 5.0 * v,
            ]
        })
        .collect();
    let data = Dataset::from_rows(2, 3, &rows).unwrap();
    let mut model = Regressor::fitnet(&data, 4, 2).unwrap();
    LevenbergMarquardt::default()
        .with_epochs(30)
        .unwrap()
        .train(&mut model, &data, &Split::all(25).unwrap())
        .unwrap();
    let probes = vec![
        [300.0, 250.0],
        [337.5, 281.0],
        [380.0, 310.0],
        [290.0, 320.0],
    ];
    (model, probes)
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("phalanx-export-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn parse(stdout: &[u8]) -> Vec<f32> {
    String::from_utf8_lossy(stdout)
        .split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect()
}

fn assert_close(got: &[f32], model: &Regressor, probes: &[[f32; 2]]) {
    let f = model.to_f32().unwrap();
    let want: Vec<f32> = probes.iter().flat_map(|p| f.predict(p).unwrap()).collect();
    assert_eq!(got.len(), want.len());
    for (g, w) in got.iter().zip(&want) {
        // libm tanhf against phalanx's own: a few ulp, amplified by the output scale.
        assert!((g - w).abs() <= 1e-4 * (1.0 + w.abs()), "{g} vs {w}");
    }
}

#[test]
fn rust_module_compiles_and_agrees() {
    let (model, probes) = trained();
    let dir = scratch("rust");
    let calls: String = probes
        .iter()
        .map(|p| {
            format!(
                "    for v in net::predict(&[{:?}, {:?}]) {{ println!(\"{{v:?}}\"); }}\n",
                p[0], p[1]
            )
        })
        .collect();
    let src = format!(
        "mod net {{\n{}\n}}\nfn main() {{\n{calls}}}\n",
        model.to_rust_module().unwrap()
    );
    std::fs::write(dir.join("main.rs"), src).unwrap();
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let status = Command::new(rustc)
        .args(["--edition", "2021", "-O", "-o"])
        .arg(dir.join("net"))
        .arg(dir.join("main.rs"))
        .status()
        .expect("rustc runs");
    assert!(status.success());
    let out = Command::new(dir.join("net")).output().unwrap();
    assert_close(&parse(&out.stdout), &model, &probes);
}

#[test]
fn c_header_compiles_and_agrees() {
    let (model, probes) = trained();
    let dir = scratch("c");
    std::fs::write(dir.join("net.h"), model.to_c_header("arm").unwrap()).unwrap();
    let calls: String = probes
        .iter()
        .map(|p| format!("  {{ float in[2] = {{{:?}f, {:?}f}}; float out[ARM_OUTPUTS]; arm_predict(in, out); for (int j = 0; j < ARM_OUTPUTS; ++j) printf(\"%.9g\\n\", out[j]); }}\n", p[0], p[1]))
        .collect();
    let src = format!(
        "#include <stdio.h>\n#include \"net.h\"\nint main(void) {{\n{calls}  return 0;\n}}\n"
    );
    std::fs::write(dir.join("main.c"), src).unwrap();
    let status = Command::new("cc")
        .args(["-std=c99", "-O2", "-Wall", "-Werror", "-o"])
        .arg(dir.join("net"))
        .arg(dir.join("main.c"))
        .arg("-lm")
        .status()
        .expect("a C compiler (cc) runs");
    assert!(status.success());
    let out = Command::new(dir.join("net")).output().unwrap();
    assert_close(&parse(&out.stdout), &model, &probes);
}
