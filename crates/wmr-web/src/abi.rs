//! The WebAssembly exports the page calls (`www/wmr.js`): memory for the request, [`handle`]
//! on it, and the reply's address and length. Requests and replies are UTF-8 JSON.
//!
//! The protocol, from JavaScript: `p = wmr_alloc(n)`, write the request's `n` bytes at `p`,
//! `wmr_handle(p, n)` (which frees the request), then read `wmr_reply_len()` bytes at
//! `wmr_reply_ptr()`; the reply stays valid until the next `wmr_handle`.
#![allow(unsafe_code)]

use std::cell::RefCell;

thread_local! {
    /// The last reply (one thread: the page's worker).
    static REPLY: RefCell<String> = const { RefCell::new(String::new()) };
}

/// Allocates `len` bytes for a request and returns their address (never null; `len` 0 gives a
/// dangling but aligned address).
#[no_mangle]
pub extern "C" fn wmr_alloc(len: usize) -> *mut u8 {
    let mut v = std::mem::ManuallyDrop::new(Vec::<u8>::with_capacity(len));
    v.as_mut_ptr()
}

/// Handles the request of `len` bytes at `ptr` (allocated by [`wmr_alloc`] with this `len`,
/// and freed here) and keeps the reply for [`wmr_reply_ptr`] / [`wmr_reply_len`].
///
/// # Safety
/// `ptr` must come from `wmr_alloc(len)` and hold `len` initialised bytes; it is not used after.
#[no_mangle]
pub unsafe extern "C" fn wmr_handle(ptr: *mut u8, len: usize) {
    // SAFETY: the caller passes wmr_alloc's buffer of capacity `len`, with `len` bytes written.
    let bytes = unsafe { Vec::from_raw_parts(ptr, len, len) };
    let reply = match std::str::from_utf8(&bytes) {
        Ok(text) => super::handle(text),
        Err(_) => super::handle("not UTF-8"),
    };
    REPLY.with(|r| *r.borrow_mut() = reply);
}

/// The last reply's address.
#[no_mangle]
pub extern "C" fn wmr_reply_ptr() -> *const u8 {
    REPLY.with(|r| r.borrow().as_ptr())
}

/// The last reply's length in bytes.
#[no_mangle]
pub extern "C" fn wmr_reply_len() -> usize {
    REPLY.with(|r| r.borrow().len())
}
