fn main() {
    eprintln!("svazek: not yet implemented");
    std::process::exit(1);
}
