//! `snell brdf`: check a BRDF plugin, or query it: `check`, `eval`, `sample`.

use super::exit;
use crate::plugin;
use crate::report::Failure;
use std::io::Write;
use std::path::PathBuf;

/// The arguments of `snell brdf`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// plugin name or path
    plugin: String,
    /// material parameter or plugin option
    #[arg(long = "param", value_name = "KEY=VALUE")]
    params: Vec<String>,
    /// also search this directory for plugins
    #[arg(long = "dir", value_name = "DIR")]
    dirs: Vec<PathBuf>,
    /// allow a plugin given by an explicit path
    #[arg(long)]
    allow_plugin_path: bool,
    #[command(subcommand)]
    action: BrdfAction,
}

/// What `snell brdf` does with the plugin.
#[derive(clap::Subcommand, Debug)]
pub enum BrdfAction {
    /// Run the conformance battery and print a table; exit 1 on a failure.
    Check {
        /// samples per chi-square test
        #[arg(long, default_value_t = 1_000_000)]
        samples: usize,
    },
    /// Print {"f":[r,g,b],"pdf":p} for one pair (local frame, N = +Z; f without the cosine).
    Eval {
        /// outgoing direction X,Y,Z (towards the viewer)
        #[arg(long, allow_hyphen_values = true)]
        wo: String,
        /// incoming direction X,Y,Z (towards the light)
        #[arg(long, allow_hyphen_values = true)]
        wi: String,
    },
    /// Print {"wi":[…],"weight":[…],"pdf":p,"lobe":"…"} for one sample (weight = f|cos|/pdf).
    Sample {
        /// outgoing direction X,Y,Z
        #[arg(long, allow_hyphen_values = true)]
        wo: String,
        /// three uniforms U1,U2,U3 in [0, 1)
        #[arg(long)]
        u: String,
    },
}

/// Runs `snell brdf`; returns the exit code.
pub fn run(args: Args) -> i32 {
    let Args {
        plugin,
        params,
        dirs,
        allow_plugin_path,
        action,
    } = args;

    let search = plugin::search_dirs(&dirs);
    let p = match plugin::find(&plugin, plugin::Kind::Brdf, &search, allow_plugin_path) {
        Ok(p) => p,
        Err(e) => {
            esay!("error: {e}");
            return exit::input();
        }
    };
    let (material, options) = match crate::conformance::parse_params(&params) {
        Ok(x) => x,
        Err(e) => {
            esay!("error: {e}");
            return exit::input();
        }
    };
    let m = material.unwrap_or(crate::conformance::default_sets()[1].material);
    let result =
        match action {
            BrdfAction::Check { samples } => {
                let sets = match material {
                    Some(m) => vec![crate::conformance::ParamSet {
                        name: "given".into(),
                        material: m,
                        energy_conserving: m.kd.max_channel() == 0.0,
                        gltf: None,
                    }],
                    None => crate::conformance::sets_for(&p),
                };
                crate::conformance::check(&p, &sets, &options, samples.max(1000)).map(|rows| {
                    let failed = rows.iter().filter(|r| !r.pass).count();
                    let skipped = rows.iter().filter(|r| r.skipped).count();
                    say!("{}", crate::conformance::table(&rows));
                    say!(
                        "{}: {} passed, {} failed, {} skipped",
                        p.name,
                        rows.len() - failed - skipped,
                        failed,
                        skipped
                    );
                    if failed > 0 {
                        exit::of(Failure::Running)
                    } else {
                        exit::DONE
                    }
                })
            }
            BrdfAction::Eval { wo, wi } => crate::conformance::eval(&p, &m, &options, &wo, &wi)
                .map(|j| {
                    say!("{j}");
                    exit::DONE
                }),
            BrdfAction::Sample { wo, u } => crate::conformance::sample(&p, &m, &options, &wo, &u)
                .map(|j| {
                    say!("{j}");
                    exit::DONE
                }),
        };
    match result {
        Ok(code) => code,
        Err(e) => {
            esay!("error: {e}");
            exit::of(e.failure())
        }
    }
}
