//! tmp
pub mod channel;
pub mod error;
pub mod statespace;
pub use channel::*;
pub use error::SsError;
pub use statespace::StateSpace;
