//! Matrix Market reader: `parse_matrix_market` on arbitrary text (bytes that are not UTF-8
//! become U+FFFD, as `read_matrix_market` does), then the dense conversion of small results.
#![no_main]

use libfuzzer_sys::fuzz_target;
use rotorvib_fuzz::{DENSE_CHECK_LIMIT, check_error, check_sparse, path};

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    match rotorvib_io::parse_matrix_market(&text, path()) {
        Ok(mm) => {
            assert_eq!(mm.header.nrows, mm.data.nrows());
            assert_eq!(mm.header.ncols, mm.data.ncols());
            check_sparse(&mm.data);
            let _ = mm.data.compressed();
            if mm.header.nrows.saturating_mul(mm.header.ncols) <= DENSE_CHECK_LIMIT {
                let _ = mm.data.to_dense();
            }
        }
        Err(e) => check_error(&e),
    }
});
