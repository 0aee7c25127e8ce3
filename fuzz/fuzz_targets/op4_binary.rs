//! OP4 reader, binary branch: the first byte chooses the record-marker word (4 or 8 bytes) and
//! byte order, and a header record marker is put in front of the rest, so every execution
//! exercises the binary parser (records, markers, column headers, strings, bigmat).
#![no_main]

use libfuzzer_sys::fuzz_target;
use rotorvib_fuzz::check_op4;

fuzz_target!(|data: &[u8]| {
    // The seeds are real binary files: keep them as they are when they already start with a
    // marker, so that the mutations explore around valid files.
    let bytes = if data.len() >= 4 && {
        let m = [data[0], data[1], data[2], data[3]];
        [i32::from_le_bytes(m), i32::from_be_bytes(m)]
            .iter()
            .any(|&v| v == 24 || v == 48)
    } {
        data.to_vec()
    } else {
        let Some((&sel, rest)) = data.split_first() else {
            return;
        };
        let marker: i32 = if sel & 1 == 0 { 24 } else { 48 };
        let mut v = if sel & 2 == 0 {
            marker.to_le_bytes().to_vec()
        } else {
            marker.to_be_bytes().to_vec()
        };
        v.extend_from_slice(rest);
        v
    };
    check_op4(&bytes);
});
