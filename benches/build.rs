//! With the `daqp` feature, builds DAQP (the dense dual active-set QP solver the latency
//! harness compares with) from its C sources and our shim over them. DAQP is no crate: its
//! sources come from the PyPI sdist `daqp==0.11.0` (its `csrc/` folder), named by `DAQP_SRC`;
//! `.ci/run` downloads and unpacks it.

fn main() {
    #[cfg(feature = "daqp")]
    daqp();
}

#[cfg(feature = "daqp")]
#[allow(clippy::panic)] // a build script that cannot build stops, saying why
fn daqp() {
    println!("cargo:rerun-if-env-changed=DAQP_SRC");
    println!("cargo:rerun-if-changed=daqp/shim.c");
    let Some(src) = std::env::var_os("DAQP_SRC") else {
        panic!(
            "the daqp feature needs DAQP_SRC: the csrc/ folder of the PyPI sdist daqp==0.11.0 \
             (python3 -m pip download daqp==0.11.0 --no-deps --no-binary :all:)"
        );
    };
    let src = std::path::PathBuf::from(src);
    let mut build = cc::Build::new();
    build
        .include(src.join("include"))
        .file("daqp/shim.c")
        .opt_level(3)
        // The flags DAQP's own Python package builds it with (its setup.py), but profiling.
        .flag("-fassociative-math")
        .flag("-fno-signed-zeros")
        .flag("-fno-trapping-math")
        .warnings(false);
    // DAQP's own files, as its setup.py lists them.
    for f in [
        "api",
        "avi",
        "auxiliary",
        "bnb",
        "daqp",
        "daqp_prox",
        "eq_elim",
        "factorization",
        "hierarchical",
        "presolve",
        "utils",
    ] {
        build.file(src.join("src").join(format!("{f}.c")));
    }
    build.compile("rocmpc_daqp");
}
