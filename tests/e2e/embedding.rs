//! slung embedded in a user's crate: `examples/embed` depends on the root crate alone, and
//! none of the command line comes with it.

use crate::common::{root, temp_dir};

/// Regression (#13): embedding slung used to need slung-cli, and with it clap, plotters,
/// ctrlc and the progress bars.
#[test]
fn a_crate_that_depends_only_on_slung_gets_no_command_line_crate() {
    let dir = temp_dir();
    let root = root();
    let manifest = std::fs::read_to_string(root.join("examples/embed/Cargo.toml")).unwrap();
    let manifest = manifest.replace("path = \"../..\"", &format!("path = {:?}", root.display().to_string()));
    assert!(manifest.contains(&root.display().to_string()), "the path dependency was rewritten");
    std::fs::write(dir.path().join("Cargo.toml"), manifest).unwrap();
    std::fs::create_dir(dir.path().join("src")).unwrap();
    std::fs::copy(root.join("examples/embed/src/main.rs"), dir.path().join("src/main.rs")).unwrap();
    // The workspace's lock file: the same versions, resolved without the network.
    std::fs::copy(root.join("Cargo.lock"), dir.path().join("Cargo.lock")).unwrap();
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = std::process::Command::new(cargo)
        .args(["tree", "--offline", "--edges", "normal", "--prefix", "none", "--format", "{p}"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let tree = String::from_utf8_lossy(&out.stdout);
    let names: Vec<&str> = tree.lines().filter_map(|l| l.split_whitespace().next()).collect();
    for wanted in ["slung", "slung-sim", "slung-control", "slung-dynamics", "slung-avoidance", "mcap"] {
        assert!(names.contains(&wanted), "{wanted} is missing from\n{tree}");
    }
    for unwanted in ["slung-cli", "clap", "plotters", "indicatif", "ctrlc", "dejavu"] {
        assert!(!names.contains(&unwanted), "{unwanted} came with slung:\n{tree}");
    }
}
