//! OP4 reader, ASCII branch: the input is forced to be text (its first four bytes never read as
//! the binary record marker 24 or 48), so every execution exercises the ASCII parser.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rotorvib_fuzz::check_op4;

fuzz_target!(|data: &[u8]| {
    let mut bytes = data.to_vec();
    // A binary file starts with the 4-byte record length 24 or 48 (either byte order); an ASCII
    // header line starts with an 8-column integer, i.e. blanks or digits.
    if bytes.len() >= 4 {
        let m = [bytes[0], bytes[1], bytes[2], bytes[3]];
        for v in [i32::from_le_bytes(m), i32::from_be_bytes(m)] {
            if v == 24 || v == 48 {
                bytes[0] = b' ';
            }
        }
    }
    check_op4(&bytes);
});
