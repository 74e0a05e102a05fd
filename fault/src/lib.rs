//! # tp2p-fault: whose fault an error is
//!
//! Every error type of the TP2P libraries implements [`Classify`]: it says whether the error
//! is the *input's* fault ([`Fault::Input`]: a missing or corrupt file, an unknown event, a bad
//! parameter; fixing the command or the file helps) or the *run's* ([`Fault::Run`]: a disk
//! error, an internal check; trying again may help). The libraries only classify; a command line
//! turns the class into an exit code in one place (the `tp2p` tool: 2 and 1).
//!
//! Hand-written rather than a crate: it is one enum and one trait, and the no_std monitor uses
//! it too, so it has no dependencies.
//!
//! ```
//! use tp2p_fault::{Classify, Fault};
//! let missing = std::io::Error::from(std::io::ErrorKind::NotFound);
//! assert_eq!(Fault::of_read(&missing), Fault::Input);
//! assert_eq!(Fault::of_read(&std::io::Error::other("disk on fire")), Fault::Run);
//! ```
#![cfg_attr(not(feature = "std"), no_std)]

/// Whose fault an error is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Fault {
    /// The input's: bad usage, an unreadable or invalid input file, an invalid parameter, an
    /// unknown event. The same command fails again until the input changes.
    Input,
    /// The run's: I/O other than reading the named input, an internal check, a resource that
    /// failed. The same command may succeed when tried again.
    Run,
}

impl Fault {
    /// `Input` if `bad`, else `Run`.
    pub const fn input_if(bad: bool) -> Self {
        if bad { Self::Input } else { Self::Run }
    }

    /// Reading a *named input*: a missing, unreadable or invalid file is the input's fault; any
    /// other I/O error (a full disk, an interrupted device) is the run's.
    #[cfg(feature = "std")]
    pub fn of_read(e: &std::io::Error) -> Self {
        use std::io::ErrorKind as K;
        Self::input_if(matches!(
            e.kind(),
            K::NotFound | K::PermissionDenied | K::IsADirectory | K::InvalidInput | K::InvalidData
        ))
    }
}

/// An error that knows whose fault it is. Wrapping errors ask the error they wrap, so the
/// outermost classified error in a chain decides.
pub trait Classify {
    /// Whose fault this error is.
    fn fault(&self) -> Fault;
}

impl<T: Classify + ?Sized> Classify for &T {
    fn fault(&self) -> Fault {
        (**self).fault()
    }
}

#[cfg(feature = "std")]
impl<T: Classify + ?Sized> Classify for Box<T> {
    fn fault(&self) -> Fault {
        (**self).fault()
    }
}
