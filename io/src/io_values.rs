//! The interior orientation in JSON documents: one object keyed by
//! [`orient_ba::models::camera::io::KEYS`] (units in the names: `c_mm`, `xp_mm`, `yp_mm`,
//! `k1_per_mm2`, `k2_per_mm4`, `k3_per_mm6`, `p1_per_mm`, `p2_per_mm`, `b1`, `b2`), in block
//! order. Schema version 1 named K1…P2 `k1`…`p2`; those keys are still read.

use std::fmt;
use std::marker::PhantomData;

use orient_ba::models::camera::{io, InteriorOrientation};
use serde::de::{self, MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// The keys of schema version 1 that differ from [`io::KEYS`], with their index.
const VERSION_1_KEYS: [(&str, usize); 5] = [
    ("k1", io::K1),
    ("k2", io::K2),
    ("k3", io::K3),
    ("p1", io::P1),
    ("p2", io::P2),
];

/// One value per IO parameter, in [`io`] block order: the values (`f64`, mm and powers of mm)
/// or their σ (`Option<f64>`, `None` = not estimated, written `null`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IoValues<T>(pub [T; io::SIZE]);

impl From<&InteriorOrientation> for IoValues<f64> {
    fn from(iop: &InteriorOrientation) -> Self {
        Self(iop.0)
    }
}

impl From<IoValues<f64>> for InteriorOrientation {
    fn from(v: IoValues<f64>) -> Self {
        InteriorOrientation(v.0)
    }
}

impl<T: Serialize> Serialize for IoValues<T> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(io::SIZE))?;
        for (key, value) in io::KEYS.iter().zip(&self.0) {
            map.serialize_entry(key, value)?;
        }
        map.end()
    }
}

impl<'de, T: Deserialize<'de> + Copy> Deserialize<'de> for IoValues<T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct IoVisitor<T>(PhantomData<T>);
        impl<'de, T: Deserialize<'de> + Copy> Visitor<'de> for IoVisitor<T> {
            type Value = IoValues<T>;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                write!(f, "an object with the keys {}", io::KEYS.join(", "))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
                let mut values: [Option<T>; io::SIZE] = [None; io::SIZE];
                while let Some(key) = map.next_key::<String>()? {
                    let index = io::KEYS.iter().position(|k| *k == key).or_else(|| {
                        VERSION_1_KEYS
                            .iter()
                            .find(|(k, _)| *k == key)
                            .map(|(_, i)| *i)
                    });
                    match index {
                        Some(i) => values[i] = Some(map.next_value()?),
                        // Other keys of the object (a camera's `name`, `sigma`, …).
                        None => {
                            map.next_value::<de::IgnoredAny>()?;
                        }
                    }
                }
                let mut out = Vec::with_capacity(io::SIZE);
                for (value, key) in values.into_iter().zip(io::KEYS) {
                    out.push(value.ok_or_else(|| de::Error::missing_field(key))?);
                }
                let array: [T; io::SIZE] = out
                    .try_into()
                    .map_err(|_| de::Error::custom("IO block of the wrong length"))?;
                Ok(IoValues(array))
            }
        }
        deserializer.deserialize_map(IoVisitor(PhantomData))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_version_1_keys() {
        let v = IoValues([1.0, 2.0, 3.0, 4e-3, -5e-5, 6e-7, 7e-6, -8e-6, 9e-5, 1e-4]);
        let text = serde_json::to_string(&v).unwrap();
        assert!(text.starts_with("{\"c_mm\":1.0,\"xp_mm\":2.0"), "{text}");
        assert!(text.contains("\"k1_per_mm2\":0.004"), "{text}");
        assert_eq!(serde_json::from_str::<IoValues<f64>>(&text).unwrap(), v);
        let old = r#"{"name":"cam","c_mm":1,"xp_mm":2,"yp_mm":3,"k1":4e-3,"k2":-5e-5,
            "k3":6e-7,"p1":7e-6,"p2":-8e-6,"b1":9e-5,"b2":1e-4}"#;
        assert_eq!(serde_json::from_str::<IoValues<f64>>(old).unwrap(), v);
        let sigma = IoValues([
            Some(0.1),
            None,
            None,
            None,
            None,
            None,
            None,
            None,
            None,
            None,
        ]);
        let text = serde_json::to_string(&sigma).unwrap();
        assert!(text.contains("\"xp_mm\":null"), "{text}");
        assert_eq!(
            serde_json::from_str::<IoValues<Option<f64>>>(&text).unwrap(),
            sigma
        );
        let missing = r#"{"c_mm":1}"#;
        let e = serde_json::from_str::<IoValues<f64>>(missing).unwrap_err();
        assert!(e.to_string().contains("missing field `xp_mm`"), "{e}");
    }
}
