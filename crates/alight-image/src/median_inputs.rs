//! The 0-1 inputs of a median network whose k x k window arrives as k sorted columns: the
//! domain on which the 0-1 principle decides it (`build.rs` prunes the networks on it, the tests
//! check them on it).

/// How many such inputs a k x k window has: each column holds 0 to k ones, `(k + 1)^k`.
pub fn count(k: usize) -> usize {
    (k + 1).pow(k as u32)
}

/// Input number `code` (below [`count`]) on `wires` (`k * k` of them, wire `c * k + r` rank `r`
/// of column `c`): column `c` holds the `c`-th base-`(k + 1)` digit of `code` ones, sorted
/// ascending down it (zeros first).
pub fn fill(k: usize, code: usize, wires: &mut [u8]) {
    let mut c = code;
    for col in 0..k {
        let ones = c % (k + 1);
        c /= k + 1;
        for r in 0..k {
            wires[col * k + r] = u8::from(r >= k - ones);
        }
    }
}
