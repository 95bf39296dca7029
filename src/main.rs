//! The `slidewire` binary: the command line with the paper's six laws. A program of your own
//! with laws of its own is the same one line with its own registry (see `slidewire::cli`).

fn main() -> std::process::ExitCode {
    slidewire::cli::main(slidewire_controller::Registry::paper())
}
