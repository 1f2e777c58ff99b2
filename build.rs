//! Build script: finds Debian's Ipopt with pkg-config, compiles the C shim in `ffi/`, links `-lipopt`.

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

    let (Some(cflags), Some(version)) = (pkg_config(&["--cflags"]), pkg_config(&["--modversion"]))
    else {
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

    // `pkg-config --libs ipopt` also names -llapack -lblas, whose -dev packages Debian does not
    // install with Ipopt; libipopt.so already depends on the runtime libraries it needs.
    println!("cargo:rustc-link-lib=dylib=ipopt");
    println!("cargo:rustc-env=PLAN_IPOPT_VERSION={version}");
}
