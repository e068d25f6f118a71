//! The C interface from C: the committed header is what cbindgen generates, and a C program
//! compiled by the system C compiler and linked against the static library plans a scenario
//! and checks the result.
#![allow(clippy::panic, clippy::unwrap_used, clippy::expect_used)] // a failing test panics

use std::path::{Path, PathBuf};
use std::process::Command;

fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// target/<profile>, from this test executable's path (target/<profile>/deps/c_program-...).
fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    exe.parent().and_then(Path::parent).unwrap().to_path_buf()
}

#[test]
fn committed_header_is_the_generated_one() {
    let generated = std::fs::read_dir(profile_dir().join("build"))
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path().join("out/rocmpc.h"))
        .filter(|p| p.exists())
        .max_by_key(|p| std::fs::metadata(p).and_then(|m| m.modified()).ok())
        .expect("build.rs generated a header");
    let committed = std::fs::read_to_string(manifest().join("include/rocmpc.h")).unwrap();
    let fresh = std::fs::read_to_string(&generated).unwrap();
    assert_eq!(
        committed,
        fresh,
        "include/rocmpc.h is stale: copy {} over it",
        generated.display()
    );
}

#[test]
fn a_c_program_plans_through_the_static_library() {
    // `cargo test` builds the library as an rlib for the tests; the staticlib a C program
    // links is made by a build of the library itself, in the same profile.
    let release = profile_dir().file_name().is_some_and(|n| n == "release");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut build = Command::new(cargo);
    build
        .current_dir(manifest())
        .args(["build", "-p", "rocmpc-capi", "--lib"]);
    if release {
        build.arg("--release");
    }
    assert!(
        build.status().expect("cargo runs").success(),
        "building the staticlib failed"
    );
    let lib = profile_dir().join("librocmpc_capi.a");
    assert!(lib.exists(), "no {}", lib.display());
    let exe = profile_dir().join("rocmpc-c-test");
    let cc = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let status = Command::new(&cc)
        .args(["-std=c11", "-Wall", "-Wextra", "-Werror", "-O2"])
        .arg("-I")
        .arg(manifest().join("include"))
        .arg(manifest().join("tests/plan.c"))
        .arg(&lib)
        .args(["-lm", "-lpthread", "-ldl", "-o"])
        .arg(&exe)
        .status()
        .expect("a C compiler");
    assert!(status.success(), "C compile or link failed");
    let out = Command::new(&exe).output().unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    println!("{text}");
    assert!(out.status.success() && text.contains("PASS"), "{text}");
}
