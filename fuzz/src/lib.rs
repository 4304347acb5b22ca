//! What every fuzz target shares: the input split into a document and a
//! tail of numbers, and the checks that hold for any input.
//!
//! An input is `document 0x00 numbers`: the document is what a user would
//! load (JSON, CSV, URDF); the numbers, eight bytes each as `f64`, are what
//! the loaded value is then asked to compute on, NaN and infinities
//! included.

/// A fuzz input's first byte (which case of a target to run), its
/// document and its numbers; `None` for an empty input.
pub fn case(data: &[u8]) -> Option<(u8, &[u8], Vec<f64>)> {
    let (&kind, rest) = data.split_first()?;
    let (doc, numbers) = split(rest);
    Some((kind, doc, numbers))
}

/// The document and the numbers of a fuzz input.
pub fn split(data: &[u8]) -> (&[u8], Vec<f64>) {
    let (doc, tail) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    let numbers = tail
        .chunks_exact(8)
        .take(64)
        .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
        .collect();
    (doc, numbers)
}

/// The `i`-th number, cycling, or 0 without numbers.
pub fn number(numbers: &[f64], i: usize) -> f64 {
    if numbers.is_empty() {
        0.0
    } else {
        numbers[i % numbers.len()]
    }
}

/// `n` numbers, cycling.
pub fn numbers(numbers: &[f64], n: usize) -> Vec<f64> {
    (0..n).map(|i| number(numbers, i)).collect()
}

/// Deserialises `T` from the document: any bytes must give a value or an
/// error, never a panic.
pub fn load<T: serde::de::DeserializeOwned>(doc: &[u8]) -> Option<T> {
    serde_json::from_slice(doc).ok()
}

/// A result that is `Ok` must be finite.
pub fn assert_finite(what: &str, values: impl IntoIterator<Item = f64>) {
    for v in values {
        assert!(v.is_finite(), "{what} returned {v}");
    }
}
