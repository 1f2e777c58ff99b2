//! Build script: finds Debian's Ipopt with pkg-config, compiles the C shim in `ffi/` and links Ipopt.
//! Default: Ipopt, MUMPS and the GCC runtimes from their static archives (`static_link`), ~10 %
//! faster at N = 20 with byte-identical output (BENCHMARKS.md, "Static linking"); where an archive
//! is missing it links `-lipopt` with a warning naming it. `PLAN_STATIC_IPOPT=0` links `-lipopt`
//! dynamically; `PLAN_STATIC_IPOPT=1` insists on the static link and stops on a missing archive.

use std::path::Path;
use std::process::{Command, exit};

const INSTALL_HINT: &str = "install Debian's package coinor-libipopt-dev (and pkg-config; g++ for the \
                            static link): sudo apt-get install -y coinor-libipopt-dev pkg-config g++";

fn pkg_config(args: &[&str]) -> Option<String> {
    let output = Command::new("pkg-config").args(args).arg("ipopt").output().ok()?;
    if !output.status.success() {
        return None;
    }
    Some(String::from_utf8_lossy(&output.stdout).trim().to_string())
}

/// What `PLAN_STATIC_IPOPT` asks for.
#[derive(Clone, Copy, PartialEq)]
enum Mode {
    /// Unset or empty: static where every archive is there, else dynamic with a warning.
    Default,
    /// `1`: static or a build error.
    Static,
    /// `0`: `-lipopt`.
    Dynamic,
}

fn main() {
    println!("cargo:rerun-if-changed=ffi/ipopt_shim.c");
    println!("cargo:rerun-if-changed=ffi/ipopt_shim.h");
    println!("cargo:rerun-if-env-changed=PKG_CONFIG_PATH");
    println!("cargo:rerun-if-env-changed=PLAN_STATIC_IPOPT");

    let mode = match std::env::var("PLAN_STATIC_IPOPT").as_deref() {
        Err(_) | Ok("") => Mode::Default,
        Ok("1") => Mode::Static,
        Ok("0") => Mode::Dynamic,
        Ok(other) => {
            eprintln!(
                "error: PLAN_STATIC_IPOPT={other:?} is not 0 (link -lipopt dynamically) or 1 (static archives only); \
                 unset it for the default (static, dynamic where an archive is missing)"
            );
            exit(1);
        }
    };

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

    let link = match mode {
        Mode::Dynamic => "dynamic",
        Mode::Static | Mode::Default => match static_libraries() {
            Ok(search) => {
                static_link(&search);
                "static"
            }
            Err(missing) if mode == Mode::Static => {
                eprintln!("error: PLAN_STATIC_IPOPT=1 needs {missing}");
                exit(1);
            }
            Err(missing) => {
                println!(
                    "cargo:warning=linking Ipopt dynamically (-lipopt): the default static link needs {missing} \
                     (PLAN_STATIC_IPOPT=0 asks for the dynamic link and silences this warning)"
                );
                "dynamic"
            }
        },
    };
    if link == "dynamic" {
        // `pkg-config --libs ipopt` also names -llapack -lblas, whose -dev packages Debian does
        // not install with Ipopt; libipopt.so already depends on the runtime libraries it needs.
        println!("cargo:rustc-link-lib=dylib=ipopt");
    }
    println!("cargo:rustc-env=PLAN_IPOPT_VERSION={version}");
    println!("cargo:rustc-env=PLAN_IPOPT_LINK={link}");
}

/// MUMPS's sequential archives, in link order (after Ipopt's), all from libmumps-seq-dev.
const MUMPS: [&str; 4] = ["dmumps_seq", "mumps_common_seq", "pord_seq", "mpiseq_seq"];
/// Shared objects linked by their file names (`-l:FILE`, no static archives without their -dev
/// packages), with the Debian package that has each; after MUMPS, before the GCC runtimes.
const SHARED: [(&str, &str); 5] = [
    ("libesmumps-7.0.so", "libscotch-7.0"),
    ("libscotch-7.0.so", "libscotch-7.0"),
    ("libscotcherr-7.0.so", "libscotch-7.0"),
    ("liblapack.so.3", "liblapack3"),
    ("libblas.so.3", "libblas3"),
];
/// The GCC runtimes' archives, last in link order, with the Debian package that brings each
/// (coinor-libipopt-dev pulls in gfortran and gcc; g++ is not among its dependencies).
const RUNTIMES: [(&str, &str); 3] = [("gfortran", "gfortran"), ("quadmath", "gcc"), ("stdc++", "g++")];

/// The directories of the static link: Ipopt's libdir, the multiarch libdir and the GCC runtimes'
/// directory, after checking that every file the link names is in one of them. `Err` names the
/// first missing file and the Debian package that has it. LAPACK, BLAS, Scotch and glibc stay
/// shared.
fn static_libraries() -> Result<Vec<String>, String> {
    let libdir = pkg_config(&["--variable=libdir"]).unwrap_or_else(|| "/usr/lib".to_string());
    let multiarch = compiler_output("-print-multiarch")
        .filter(|triple| !triple.is_empty())
        .ok_or("the multiarch library directory, which `cc -print-multiarch` did not name (Debian package gcc)")?;
    let multiarch = format!("/usr/lib/{multiarch}");
    let found = |dir: &str, file: &str, package: &str| -> Result<(), String> {
        let path = format!("{dir}/{file}");
        if !Path::new(&path).exists() {
            // Watch the directory the file would appear in (cargo scans it), so that installing
            // the package brings the static link back without touching the tree.
            println!("cargo:rerun-if-changed={}", if Path::new(dir).is_dir() { dir } else { &path });
            return Err(format!("{path} (Debian package {package})"));
        }
        println!("cargo:rerun-if-changed={path}");
        Ok(())
    };
    found(&libdir, "libipopt.a", "coinor-libipopt-dev")?;
    for name in MUMPS {
        found(&multiarch, &format!("lib{name}.a"), "libmumps-seq-dev")?;
    }
    for (file, package) in SHARED {
        found(&multiarch, file, package)?;
    }
    let mut search = vec![libdir.clone(), multiarch.clone()];
    // The GCC runtimes live in the compiler's own directory; `cc -print-file-name` finds them.
    // It prints the bare file name when it has no such file: then the file is expected next to
    // libgcc.a (`cc -print-libgcc-file-name`).
    let absolute = |path: String| Path::new(&path).is_absolute().then_some(path);
    let gcc_dir = compiler_output("-print-libgcc-file-name")
        .and_then(absolute)
        .and_then(|libgcc| Path::new(&libgcc).parent().map(|d| d.display().to_string()));
    for (name, package) in RUNTIMES {
        let file = format!("lib{name}.a");
        let path = compiler_output(&format!("-print-file-name={file}")).and_then(absolute);
        let dir = path.and_then(|p| Path::new(&p).parent().map(|d| d.display().to_string())).or(gcc_dir.clone());
        let Some(dir) = dir else {
            return Err(format!("{file} in the C compiler's library directory (Debian package {package})"));
        };
        found(&dir, &file, package)?;
        if !search.contains(&dir) {
            search.push(dir);
        }
    }
    Ok(search)
}

/// Emits the static link. The archives are kept out of the rlib (`-bundle`) and passed to the
/// final link in dependency order: Ipopt, MUMPS, the shared objects, the GCC runtimes, libm, libdl.
fn static_link(search: &[String]) {
    for dir in search {
        println!("cargo:rustc-link-search=native={dir}");
    }
    for name in std::iter::once("ipopt").chain(MUMPS) {
        println!("cargo:rustc-link-lib=static:-bundle={name}");
    }
    for (file, _) in SHARED {
        println!("cargo:rustc-link-arg=-l:{file}");
    }
    for (name, _) in RUNTIMES {
        println!("cargo:rustc-link-lib=static:-bundle={name}");
    }
    println!("cargo:rustc-link-lib=dylib=m");
    println!("cargo:rustc-link-lib=dylib=dl");
}

/// The C compiler's answer to one query flag (`cc -print-…`), trimmed.
fn compiler_output(flag: &str) -> Option<String> {
    let output = Command::new("cc").arg(flag).output().ok()?;
    output.status.success().then(|| String::from_utf8_lossy(&output.stdout).trim().to_string())
}
