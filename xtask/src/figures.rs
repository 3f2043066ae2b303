//! `cargo xtask figures [figures.py args]`: build the FMU, then run examples/figures.py in the
//! pinned venv. It reproduces the paper's figures 5-17 through the FMU into
//! docs/figures/ (see docs/control.md; `--help` lists the script's options, e.g. `--serial`,
//! `--scheduler ADDRESS`, `--only fig05,fig10`). Then the branch figures of docs/physics.md
//! (examples/branch_diagrams.rs for the data, examples/plot_branches.py for
//! docs/branches_*.png); `--only branches` draws only those.

use std::process::Command;

pub fn run(args: &[String]) -> Result<(), String> {
    let (args, branches, paper) = split_only(args);
    if paper {
        let fmu = super::fmu()?;
        let python = super::venv()?;
        let mut cmd = Command::new(python);
        cmd.current_dir(super::root()).arg("examples/figures.py").arg("--fmu").arg(&fmu).args(&args);
        super::run(&mut cmd)?;
    }
    if branches {
        let data = super::root().join("out/branches");
        super::run(super::cargo().args(["run", "--release", "-p", "magpipe", "--example", "branch_diagrams", "--"]).arg(&data))?;
        let python = super::venv()?;
        super::run(Command::new(python).current_dir(super::root()).arg("examples/plot_branches.py").arg("--data").arg(&data))?;
    }
    Ok(())
}

/// The arguments for figures.py without the pseudo-figure `branches` in `--only`, and whether
/// the branch figures and the paper's figures are wanted.
fn split_only(args: &[String]) -> (Vec<String>, bool, bool) {
    let Some(at) = args.iter().position(|a| a == "--only") else {
        return (args.to_vec(), true, true);
    };
    let list = args.get(at + 1).cloned().unwrap_or_default();
    let branches = list.split(',').any(|f| f.trim() == "branches");
    let rest: Vec<&str> = list.split(',').map(str::trim).filter(|f| !f.is_empty() && *f != "branches").collect();
    let mut out: Vec<String> = args[..at].to_vec();
    if !rest.is_empty() {
        out.push("--only".into());
        out.push(rest.join(","));
    }
    out.extend(args.iter().skip(at + 2).cloned());
    (out, branches, !rest.is_empty())
}
