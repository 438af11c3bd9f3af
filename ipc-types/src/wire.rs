//! A message as the bytes it is on the bus, and back: what a bridge between hosts carries.
//!
//! Every message is `#[repr(C)]`, fixed-size, with explicit padding fields and only numbers in
//! it, so its bytes are exactly the layout the contract documents and any bit pattern of the
//! right length is some message (which [`crate::Validate`] may still refuse).

use crate::msg::{Header, Message};

/// Why bytes are not a message of the expected type.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{got} bytes where a {message} has {expected}")]
pub struct WireError {
    /// The message type expected.
    pub message: &'static str,
    /// Its size.
    pub expected: usize,
    /// The length received.
    pub got: usize,
}

/// The message's bytes, as they lie in shared memory.
pub fn as_bytes<T: Message>(msg: &T) -> &[u8] {
    // SAFETY: T is repr(C), Copy, of plain numbers with explicit padding fields (the `Message`
    // contract), so all its size_of::<T>() bytes are initialised; the slice borrows msg.
    unsafe { std::slice::from_raw_parts((msg as *const T).cast::<u8>(), std::mem::size_of::<T>()) }
}

/// The message in `bytes`, unvalidated; an error unless there are exactly `size_of::<T>()`.
pub fn from_bytes<T: Message>(bytes: &[u8]) -> Result<T, WireError> {
    let expected = std::mem::size_of::<T>();
    if bytes.len() != expected {
        return Err(WireError {
            message: short_name::<T>(),
            expected,
            got: bytes.len(),
        });
    }
    // SAFETY: the length is checked; every bit pattern is a valid T (numbers only, see the
    // module doc); read_unaligned allows any alignment of the network buffer.
    Ok(unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<T>()) })
}

/// The [`Header`] every message starts with, read from the front of `bytes` (`None` if they
/// are shorter than one).
pub fn header(bytes: &[u8]) -> Option<Header> {
    if bytes.len() < std::mem::size_of::<Header>() {
        return None;
    }
    // SAFETY: the length is checked; a Header is repr(C) numbers with explicit padding, valid
    // for any bit pattern; read_unaligned allows any alignment.
    Some(unsafe { std::ptr::read_unaligned(bytes.as_ptr().cast::<Header>()) })
}

fn short_name<T>() -> &'static str {
    let full = std::any::type_name::<T>();
    full.rsplit("::").next().unwrap_or(full)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msg::{RobotState, Trajectory};

    #[test]
    fn a_message_comes_back_from_its_bytes_and_a_wrong_length_is_refused() {
        let mut t = Trajectory {
            agent: 3,
            count: 2,
            ..Trajectory::default()
        };
        t.header.tick = 41;
        t.points[1].x = 2.5;
        let bytes = as_bytes(&t).to_vec();
        assert_eq!(bytes.len(), std::mem::size_of::<Trajectory>());
        let back: Trajectory = from_bytes(&bytes).expect("the same length");
        assert_eq!(as_bytes(&back), &bytes[..]);
        let e = from_bytes::<RobotState>(&bytes).expect_err("a trajectory is no state");
        assert_eq!(e.message, "RobotState");
        assert_eq!(e.got, bytes.len());
        // Unaligned bytes are read as well.
        let mut shifted = vec![0u8; 1];
        shifted.extend_from_slice(&bytes);
        let back: Trajectory = from_bytes(&shifted[1..]).expect("any alignment");
        assert_eq!(back.points[1].x, 2.5);
        assert_eq!(header(&bytes).map(|h| h.tick), Some(41));
        assert_eq!(header(&bytes[..10]), None);
    }
}
