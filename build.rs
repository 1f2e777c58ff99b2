//! Build script: finds Debian's Ipopt with pkg-config, compiles the C shim in `ffi/`, links `-lipopt`.
//! Opt-in: `PLAN_STATIC_IPOPT=1` links Ipopt and MUMPS from their static archives (see `link_static`).

use std::process::{Command, exit};

const INSTALL_HINT: &str = "install Debian's package coinor-libipopt-dev (and pkg-config): \
                            sudo apt-get install -y coinor-libipopt-dev pkg-config";

fn pkg_config(args: &[&str]) -> Option<String> {
    let output = Command::new("pkg-config").args(args).arg("ipopt").output().ok()?;
    if !output.status.success() {
        return None;
    }
    Some(String::from_utf8_lossy(&output.stdout).trim().to_string())
}

fn main() {
    println!("cargo:rerun-if-changed=ffi/ipopt_shim.c");
    println!("cargo:rerun-if-changed=ffi/ipopt_shim.h");
    println!("cargo:rerun-if-env-changed=PKG_CONFIG_PATH");

    let (Some(cflags), Some(version)) = (pkg_config(&["--cflags"]), pkg_config(&["--modversion"])) else {
        eprintln!("error: Ipopt was not found by pkg-config; {INSTALL_HINT}");
        exit(1);
    };

    let mut build = cc::Build::new();
    build.file("ffi/ipopt_shim.c").include("ffi").warnings(true).flag_if_supported("-std=c99");
    for flag in cflags.split_whitespace() {
        if let Some(dir) = flag.strip_prefix("-I") {
            build.include(dir);
        } else if let Some(define) = flag.strip_prefix("-D") {
            let (name, value) = define.split_once('=').map_or((define, None), |(n, v)| (n, Some(v)));
            build.define(name, value);
        }
    }
    build.compile("plan_ipopt_shim");

    println!("cargo:rerun-if-env-changed=PLAN_STATIC_IPOPT");
    if std::env::var("PLAN_STATIC_IPOPT").is_ok_and(|v| v == "1") {
        link_static();
    } else {
        // `pkg-config --libs ipopt` also names -llapack -lblas, whose -dev packages Debian does
        // not install with Ipopt; libipopt.so already depends on the runtime libraries it needs.
        println!("cargo:rustc-link-lib=dylib=ipopt");
    }
    println!("cargo:rustc-env=PLAN_IPOPT_VERSION={version}");
}

/// Opt-in (`PLAN_STATIC_IPOPT=1`): Ipopt, MUMPS (sequential) and the GCC runtimes from their
/// static archives; LAPACK, BLAS and Scotch (no static archives without their -dev packages) and
/// glibc stay shared, linked by their full file names.
fn link_static() {
    const MULTIARCH: &str = "/usr/lib/x86_64-linux-gnu";
    let libdir = pkg_config(&["--variable=libdir"]).unwrap_or_else(|| "/usr/lib".to_string());
    let gcc_dir = Command::new("cc")
        .arg("-print-file-name=libgfortran.a")
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .and_then(|p| std::path::Path::new(&p).parent().map(|d| d.display().to_string()));
    let archives = [
        (libdir.as_str(), "ipopt"),
        (MULTIARCH, "dmumps_seq"),
        (MULTIARCH, "mumps_common_seq"),
        (MULTIARCH, "pord_seq"),
        (MULTIARCH, "mpiseq_seq"),
    ];
    for (dir, name) in archives {
        let path = format!("{dir}/lib{name}.a");
        if !std::path::Path::new(&path).exists() {
            eprintln!("error: PLAN_STATIC_IPOPT=1 needs {path} (packages coinor-libipopt-dev, libmumps-seq-dev)");
            exit(1);
        }
        println!("cargo:rerun-if-changed={path}");
    }
    println!("cargo:rustc-link-search=native={libdir}");
    println!("cargo:rustc-link-search=native={MULTIARCH}");
    if let Some(dir) = &gcc_dir {
        println!("cargo:rustc-link-search=native={dir}");
    }
    // Kept out of the rlib (`-bundle`) and passed to the final link in dependency order.
    for (_, name) in archives {
        println!("cargo:rustc-link-lib=static:-bundle={name}");
    }
    for shared in ["libesmumps-7.0.so", "libscotch-7.0.so", "libscotcherr-7.0.so", "liblapack.so.3", "libblas.so.3"] {
        println!("cargo:rustc-link-arg=-l:{shared}");
    }
    for runtime in ["gfortran", "quadmath", "stdc++"] {
        println!("cargo:rustc-link-lib=static:-bundle={runtime}");
    }
    println!("cargo:rustc-link-lib=dylib=m");
    println!("cargo:rustc-link-lib=dylib=dl");
}
