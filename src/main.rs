//! The `svazek` binary: see [`svazek::cli`].

fn main() {
    std::process::exit(svazek::cli::run(std::env::args_os()));
}
