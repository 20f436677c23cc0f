//! The typed error of everything that reads input or writes output.

use std::path::PathBuf;

/// An error with the file (and line where known) it came from.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Anything wrong with an input file: `line` is 1-based where the cause is known.
    #[error("{}{}: {msg}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Input {
        path: PathBuf,
        line: Option<usize>,
        msg: String,
    },
    /// A scene that is well-formed but cannot be rendered (for example no geometry).
    #[error("{0}")]
    Scene(String),
    /// Writing or reading an image failed.
    #[error("{}: {msg}", path.display())]
    Image { path: PathBuf, msg: String },
    /// Invalid command-line usage not caught by the argument parser.
    #[error("{0}")]
    Usage(String),
}

impl Error {
    pub fn input(path: impl Into<PathBuf>, line: Option<usize>, msg: impl Into<String>) -> Error {
        Error::Input {
            path: path.into(),
            line,
            msg: msg.into(),
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;

/// A number for a message: as Rust prints it when that is short, else in scientific
/// notation (`{}` prints 1e308 with 309 digits and a subnormal with over 300).
pub fn num(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-5..1e16).contains(&a) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// A vector for a message, its components as [`num`] prints them.
pub fn vec3(v: glam::DVec3) -> String {
    format!("[{}, {}, {}]", num(v.x), num(v.y), num(v.z))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_in_messages_stay_short() {
        assert_eq!(num(0.5), "0.5");
        assert_eq!(num(-3.0), "-3");
        assert_eq!(num(0.0), "0");
        assert_eq!(num(f64::NAN), "NaN");
        assert_eq!(num(1e308), "1e308");
        assert_eq!(num(-5e-324), "-5e-324");
        assert_eq!(num(1.25e-7), "1.25e-7");
        assert_eq!(vec3(glam::DVec3::new(1e-320, 0.0, 2.0)), "[1e-320, 0, 2]");
        for x in [
            1e300,
            1e-300,
            123456789.0,
            1.0 / 3.0,
            f64::MAX,
            f64::MIN_POSITIVE,
        ] {
            assert!(num(x).len() <= 24, "{x}: {}", num(x));
            assert_eq!(num(x).parse::<f64>().unwrap(), x);
        }
    }
}
