//! Generates the mutant kernels into OUT_DIR, one file per `lbcs_codegen::mutants::Mutation`,
//! with the options that lbcs's own build.rs uses.

use std::{env, fs, path::Path};

use lbcs_codegen::mutants::{self, Mutation};

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-env-changed=LBCS_TRIG");
    let out_dir = env::var_os("OUT_DIR").expect("cargo sets OUT_DIR for build scripts");
    let options = lbcs_codegen::Options::from_env()
        .unwrap_or_else(|error| panic!("lbcs-mutants build.rs: {error}"));
    for mutation in Mutation::ALL {
        let name = mutation.name();
        let source = mutants::source(mutation, &options)
            .unwrap_or_else(|error| panic!("lbcs-codegen failed for the mutant {name}: {error}"));
        let path = Path::new(&out_dir).join(format!("{name}.rs"));
        if fs::read(&path).is_ok_and(|existing| existing == source.as_bytes()) {
            continue;
        }
        fs::write(&path, source)
            .unwrap_or_else(|error| panic!("cannot write {}: {error}", path.display()));
    }
}
