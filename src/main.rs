//! The `slidewire` command line: a thin front door over the library.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};
use slidewire::commands::{self, OfflineOptions};
use slidewire_controller::ControllerKind;

/// Run the controllers of Sai et al. (ANFSMC and friends) on a simulated 2-link arm.
#[derive(Parser, Debug)]
#[command(name = "slidewire", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Run one controller offline (in-process) on the paper's scenario and print its metrics.
    Simulate {
        /// Controller: nfsmc, anfsmc, anfsmc-as, sfsmc, anftsmc or fntsmc.
        #[arg(long, short)]
        controller: ControllerKind,
        /// Symmetric actuator limit in N·m (eq. 3); the paper's saturation study uses 50.
        #[arg(long, value_name = "NM")]
        saturation: Option<f64>,
        /// Delay the command by this many control samples (the plant applies u(k − d)).
        #[arg(long, value_name = "SAMPLES", default_value_t = 0)]
        delay_samples: usize,
        #[command(flatten)]
        common: CommonArgs,
    },
    /// Run the paper's studies (Sections 4.1, 4.3, 4.4) and print one table.
    Compare {
        #[command(flatten)]
        common: CommonArgs,
    },
    /// Print the effective controller parameters as a TOML file (the paper's values, or those
    /// of --params merged over them): a starting point for your own parameter file.
    Params {
        /// TOML file to merge over the paper's values.
        #[arg(long, value_name = "FILE")]
        params: Option<PathBuf>,
    },
}

#[derive(Args, Debug)]
struct CommonArgs {
    /// Run length in seconds (default: the paper's 10 s).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// TOML file overriding controller parameters (see docs/PARAMETERS.md).
    #[arg(long, value_name = "FILE")]
    params: Option<PathBuf>,
    /// Write the metrics as JSON to this file.
    #[arg(long, value_name = "PATH")]
    json: Option<PathBuf>,
    /// Write PNG figures into this directory.
    #[arg(long, value_name = "DIR")]
    plots: Option<PathBuf>,
}

impl From<CommonArgs> for OfflineOptions {
    fn from(a: CommonArgs) -> Self {
        Self { duration_s: a.duration, params: a.params, json: a.json, plots: a.plots }
    }
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Simulate { controller, saturation, delay_samples, common } => {
            commands::simulate(controller, saturation, delay_samples, &common.into()).map(drop)
        }
        Command::Compare { common } => commands::compare(&common.into()).map(drop),
        Command::Params { params } => commands::load_params(params.as_ref()).map(|p| {
            print!("{}", p.to_toml_string());
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
