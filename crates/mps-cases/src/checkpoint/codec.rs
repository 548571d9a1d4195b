//! The binary encoding of a checkpoint: little-endian fixed-width integers,
//! floats as their IEEE-754 bits (so every `f64`, −0, NaN payloads and
//! subnormals included, reads back with the same bits), lengths before
//! sequences, a tag byte before an `Option`.

use std::collections::VecDeque;

use mps_core::{Kind, Vec2};

/// Bytes being written.
#[derive(Debug, Default)]
pub struct Encoder {
    buf: Vec<u8>,
}

impl Encoder {
    /// An empty encoder.
    pub fn new() -> Self {
        Self::default()
    }

    /// Appends `value`.
    pub fn put<T: Persist>(&mut self, value: &T) {
        value.save(self);
    }

    /// Appends raw bytes.
    pub fn bytes(&mut self, b: &[u8]) {
        self.buf.extend_from_slice(b);
    }

    /// The bytes written.
    pub fn into_bytes(self) -> Vec<u8> {
        self.buf
    }
}

/// What is wrong with encoded bytes.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("at byte {at}: {what}")]
pub struct DecodeError {
    /// Offset of the value that could not be read.
    pub at: usize,
    /// What was expected.
    pub what: String,
}

/// Bytes being read.
#[derive(Debug)]
pub struct Decoder<'a> {
    buf: &'a [u8],
    pos: usize,
}

impl<'a> Decoder<'a> {
    /// Reads `buf` from its start.
    pub fn new(buf: &'a [u8]) -> Self {
        Self { buf, pos: 0 }
    }

    /// Reads the next value.
    pub fn get<T: Persist>(&mut self) -> Result<T, DecodeError> {
        T::load(self)
    }

    /// An error at the current offset.
    pub fn error(&self, what: impl Into<String>) -> DecodeError {
        DecodeError {
            at: self.pos,
            what: what.into(),
        }
    }

    /// The next `n` bytes.
    pub fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        if self.remaining() < n {
            return Err(self.error(format!(
                "{n} bytes needed, {} left (truncated)",
                self.remaining()
            )));
        }
        let out = &self.buf[self.pos..self.pos + n];
        self.pos += n;
        Ok(out)
    }

    /// Bytes not read yet.
    pub fn remaining(&self) -> usize {
        self.buf.len() - self.pos
    }

    /// Fails unless every byte was read.
    pub fn finish(&self) -> Result<(), DecodeError> {
        match self.remaining() {
            0 => Ok(()),
            n => Err(self.error(format!("{n} bytes left over"))),
        }
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], DecodeError> {
        Ok(self.take(N)?.try_into().expect("took N bytes"))
    }

    /// A sequence length, at most the bytes left (every element takes at
    /// least one), so a corrupt length cannot ask for a huge allocation.
    fn len(&mut self) -> Result<usize, DecodeError> {
        let n = u64::load(self)?;
        match usize::try_from(n) {
            Ok(n) if n <= self.remaining() => Ok(n),
            _ => Err(self.error(format!(
                "length {n} exceeds the {} bytes left",
                self.remaining()
            ))),
        }
    }
}

/// A value that a checkpoint stores: written by `save`, read back by
/// `load` to an equal value (floats bit for bit).
pub trait Persist: Sized {
    /// Appends the value.
    fn save(&self, e: &mut Encoder);
    /// Reads a value written by `save`.
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError>;
}

impl Persist for u8 {
    fn save(&self, e: &mut Encoder) {
        e.bytes(&[*self]);
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok(d.array::<1>()?[0])
    }
}

impl Persist for u64 {
    fn save(&self, e: &mut Encoder) {
        e.bytes(&self.to_le_bytes());
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok(u64::from_le_bytes(d.array()?))
    }
}

impl Persist for u32 {
    fn save(&self, e: &mut Encoder) {
        e.bytes(&self.to_le_bytes());
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok(u32::from_le_bytes(d.array()?))
    }
}

impl Persist for usize {
    fn save(&self, e: &mut Encoder) {
        (*self as u64).save(e);
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        let v = u64::load(d)?;
        usize::try_from(v).map_err(|_| d.error(format!("{v} does not fit a usize")))
    }
}

impl Persist for f64 {
    fn save(&self, e: &mut Encoder) {
        self.to_bits().save(e);
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok(f64::from_bits(u64::load(d)?))
    }
}

impl Persist for bool {
    fn save(&self, e: &mut Encoder) {
        u8::from(*self).save(e);
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        match u8::load(d)? {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(d.error(format!("a bool is 0 or 1, found {b}"))),
        }
    }
}

impl Persist for String {
    fn save(&self, e: &mut Encoder) {
        self.len().save(e);
        e.bytes(self.as_bytes());
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        let n = d.len()?;
        let at = d.pos;
        String::from_utf8(d.take(n)?.to_vec()).map_err(|_| DecodeError {
            at,
            what: "text is not UTF-8".into(),
        })
    }
}

impl Persist for Kind {
    fn save(&self, e: &mut Encoder) {
        self.code().save(e);
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        match u8::load(d)? {
            0 => Ok(Kind::Fluid),
            1 => Ok(Kind::Wall),
            2 => Ok(Kind::Dummy),
            c => Err(d.error(format!("particle kind code {c} is not 0, 1 or 2"))),
        }
    }
}

impl Persist for Vec2 {
    fn save(&self, e: &mut Encoder) {
        self.x.save(e);
        self.y.save(e);
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok(Vec2::new(d.get()?, d.get()?))
    }
}

impl<T: Persist> Persist for Option<T> {
    fn save(&self, e: &mut Encoder) {
        match self {
            None => 0u8.save(e),
            Some(v) => {
                1u8.save(e);
                v.save(e);
            }
        }
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        match u8::load(d)? {
            0 => Ok(None),
            1 => Ok(Some(T::load(d)?)),
            b => Err(d.error(format!("an option tag is 0 or 1, found {b}"))),
        }
    }
}

impl<T: Persist> Persist for Vec<T> {
    fn save(&self, e: &mut Encoder) {
        self.len().save(e);
        for v in self {
            v.save(e);
        }
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        let n = d.len()?;
        (0..n).map(|_| T::load(d)).collect()
    }
}

impl<T: Persist> Persist for VecDeque<T> {
    fn save(&self, e: &mut Encoder) {
        self.len().save(e);
        for v in self {
            v.save(e);
        }
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok(Vec::<T>::load(d)?.into())
    }
}

impl<const N: usize> Persist for [f64; N] {
    fn save(&self, e: &mut Encoder) {
        for v in self {
            v.save(e);
        }
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        let mut out = [0.0; N];
        for v in &mut out {
            *v = d.get()?;
        }
        Ok(out)
    }
}

impl<A: Persist, B: Persist> Persist for (A, B) {
    fn save(&self, e: &mut Encoder) {
        self.0.save(e);
        self.1.save(e);
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok((d.get()?, d.get()?))
    }
}

impl<A: Persist, B: Persist, C: Persist> Persist for (A, B, C) {
    fn save(&self, e: &mut Encoder) {
        self.0.save(e);
        self.1.save(e);
        self.2.save(e);
    }
    fn load(d: &mut Decoder<'_>) -> Result<Self, DecodeError> {
        Ok((d.get()?, d.get()?, d.get()?))
    }
}

/// `Persist` for a struct, field by field in the order listed (every field
/// must be listed, or construction fails to compile).
macro_rules! persist_fields {
    ($ty:ty { $($field:ident),* $(,)? }) => {
        impl $crate::checkpoint::Persist for $ty {
            fn save(&self, e: &mut $crate::checkpoint::Encoder) {
                $(e.put(&self.$field);)*
            }
            fn load(
                d: &mut $crate::checkpoint::Decoder<'_>,
            ) -> Result<Self, $crate::checkpoint::DecodeError> {
                Ok(Self { $($field: d.get()?,)* })
            }
        }
    };
}
pub(crate) use persist_fields;

/// `Persist` for an enum of struct variants: a tag byte (the number given
/// to each variant), then the variant's fields in the order listed.
macro_rules! persist_variants {
    ($ty:ident { $($tag:literal => $variant:ident { $($field:ident),* $(,)? }),* $(,)? }) => {
        impl $crate::checkpoint::Persist for $ty {
            fn save(&self, e: &mut $crate::checkpoint::Encoder) {
                match self {
                    $($ty::$variant { $($field),* } => {
                        e.put(&($tag as u8));
                        $(e.put($field);)*
                    })*
                }
            }
            fn load(
                d: &mut $crate::checkpoint::Decoder<'_>,
            ) -> Result<Self, $crate::checkpoint::DecodeError> {
                Ok(match d.get::<u8>()? {
                    $($tag => $ty::$variant { $($field: d.get()?,)* },)*
                    t => {
                        return Err(d.error(format!(
                            "{} tag {t} is not one of its variants",
                            stringify!($ty)
                        )))
                    }
                })
            }
        }
    };
}
pub(crate) use persist_variants;

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip<T: Persist>(v: &T) -> T {
        let mut e = Encoder::new();
        e.put(v);
        let bytes = e.into_bytes();
        let mut d = Decoder::new(&bytes);
        let back = d.get().unwrap();
        d.finish().unwrap();
        back
    }

    #[test]
    fn floats_round_trip_bit_for_bit() {
        let values = vec![
            0.0,
            -0.0,
            1.0 / 3.0,
            f64::MIN_POSITIVE / 3.0,
            f64::MAX,
            f64::NEG_INFINITY,
            f64::from_bits(0x7ff8_0000_dead_beef),
            0.1 + 0.2,
        ];
        let back = round_trip(&values);
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&back), bits(&values));
    }

    #[test]
    fn composite_values_round_trip() {
        let v = (
            vec![Some((1.5, 2usize)), None],
            String::from("ünïcode"),
            (
                vec![Vec2::new(-1e-300, 7.0)],
                [3.0, -0.0],
                vec![Kind::Dummy, Kind::Fluid],
            ),
        );
        let back = round_trip(&v);
        assert_eq!(back.0, v.0);
        assert_eq!(back.1, v.1);
        assert_eq!(back.2 .0, v.2 .0);
        assert_eq!(back.2 .1[1].to_bits(), (-0.0f64).to_bits());
        assert_eq!(back.2 .2, v.2 .2);
        let q: VecDeque<(f64, f64, f64)> = [(0.0, 0.1, 2.0)].into();
        assert_eq!(round_trip(&q), q);
        assert!(round_trip(&true));
    }

    #[test]
    fn truncated_or_invalid_bytes_are_errors_not_panics() {
        let mut e = Encoder::new();
        e.put(&vec![1.0f64, 2.0, 3.0]);
        let bytes = e.into_bytes();
        for cut in 0..bytes.len() {
            let mut d = Decoder::new(&bytes[..cut]);
            assert!(d.get::<Vec<f64>>().is_err(), "cut at {cut}");
        }
        // A huge length does not allocate.
        let mut e = Encoder::new();
        e.put(&u64::MAX);
        let bytes = e.into_bytes();
        let err = Decoder::new(&bytes).get::<Vec<f64>>().unwrap_err();
        assert!(err.what.contains("exceeds"), "{err}");
        assert!(Decoder::new(&[2]).get::<bool>().is_err());
        assert!(Decoder::new(&[7]).get::<Kind>().is_err());
        let mut d = Decoder::new(&[0, 0]);
        d.get::<u8>().unwrap();
        assert!(d.finish().is_err());
    }
}
