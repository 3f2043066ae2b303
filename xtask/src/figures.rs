//! `cargo xtask figures [figures.py args]`: build the FMU, then run examples/figures.py in the
//! pinned venv. It reproduces the paper's figures 5-17 through the FMU into
//! docs/figures/ (see docs/control.md; `--help` lists the script's options, e.g. `--serial`,
//! `--scheduler ADDRESS`, `--only fig05,fig10`).

use std::process::Command;

pub fn run(args: &[String]) -> Result<(), String> {
    let fmu = super::fmu()?;
    let python = super::venv()?;
    let mut cmd = Command::new(python);
    cmd.current_dir(super::root()).arg("examples/figures.py").arg("--fmu").arg(&fmu).args(args);
    super::run(&mut cmd)
}
