//! The command's errors and their exit codes: 1 for a scenario or domain error, 2 for usage.

use std::fmt;

/// What went wrong, and so which exit code the process returns.
#[derive(Debug)]
pub struct CliError {
    kind: Kind,
    message: String,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Kind {
    /// Bad input: a scenario file, a state, an output folder (exit 1).
    Input,
    /// The command line is wrong in a way clap cannot see (exit 2).
    Usage,
    /// A bug or an environment failure (exit 1, but worded as such).
    Internal,
}

impl CliError {
    /// A scenario, state or file problem.
    pub fn input(message: impl Into<String>) -> Self {
        CliError {
            kind: Kind::Input,
            message: message.into(),
        }
    }

    /// A state that `error` refuses: outside the domain, not evaluable in f64 (an overflow), or
    /// (the Hessian's size) too large to analyse. Long states show their first links only.
    pub fn state(theta: f64, r: &[f64], error: &lbcs::DomainError) -> Self {
        const SHOWN: usize = 8;
        if let lbcs::DomainError::HessianTooLarge { .. } = error {
            return CliError::input(error.to_string());
        }
        let at = match error {
            lbcs::DomainError::HessianNotFinite => "inside the domain, but not analysable",
            lbcs::DomainError::NotFinite => "not evaluable in f64",
            _ => "outside the domain",
        };
        let r = if r.len() > SHOWN {
            format!("{:?} … ({} values)", &r[..SHOWN], r.len())
        } else {
            format!("{r:?}")
        };
        CliError::input(format!("the state θ = {theta}, r = {r} is {at}: {error}"))
    }

    /// A command-line problem that clap's parser does not catch.
    pub fn usage(message: impl Into<String>) -> Self {
        CliError {
            kind: Kind::Usage,
            message: message.into(),
        }
    }

    /// The same error, as the input's: a name that is a usage error on the command line (an
    /// unknown built-in) is the file's error when a file gives it.
    pub fn in_file(self) -> Self {
        CliError {
            kind: match self.kind {
                Kind::Usage => Kind::Input,
                other => other,
            },
            message: self.message,
        }
    }

    /// Something that should not happen.
    pub fn internal(message: impl Into<String>) -> Self {
        CliError {
            kind: Kind::Internal,
            message: message.into(),
        }
    }

    /// The process exit code.
    pub fn exit_code(&self) -> u8 {
        match self.kind {
            Kind::Usage => 2,
            Kind::Input | Kind::Internal => 1,
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

/// Shorthand for the commands' results.
pub type Result<T, E = CliError> = std::result::Result<T, E>;
