//! ROS 2 type hashes (REP-2016, version 1): `RIHS01_` and the SHA-256, in
//! hex, of a fixed JSON rendering of the type's description (its fields,
//! and the descriptions of every type it nests, sorted by name). rmw_zenoh
//! puts the hash in every key expression, so a subscriber of another
//! definition never matches. Checked against the hashes ROS 2 publishes
//! for `std_msgs/msg/String` and `sensor_msgs/msg/JointState`.

use sha2::{Digest, Sha256};

/// A field's type, as `type_description_interfaces/msg/FieldType` numbers
/// it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldType {
    /// Another message, named by the field.
    Nested(&'static str),
    /// `byte`.
    Byte,
    /// `int32`.
    Int32,
    /// `uint32`.
    Uint32,
    /// `float64`.
    Float64,
    /// `string`.
    String,
    /// An unbounded sequence (`T[]`) of a primitive or nested type.
    Sequence(&'static FieldType),
}

impl FieldType {
    /// The type's number: `FieldType.msg`'s constants, a sequence being its
    /// element's plus 144.
    fn id(&self) -> u32 {
        match self {
            Self::Nested(_) => 1,
            Self::Int32 => 6,
            Self::Uint32 => 7,
            Self::Float64 => 11,
            Self::Byte => 16,
            Self::String => 17,
            Self::Sequence(element) => element.id() + 144,
        }
    }

    fn nested(&self) -> &'static str {
        match self {
            Self::Nested(name) => name,
            Self::Sequence(element) => element.nested(),
            _ => "",
        }
    }
}

/// One field of a message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Field {
    /// Its name in the `.msg` file.
    pub name: &'static str,
    /// Its type.
    pub ty: FieldType,
}

/// A message type: its full name (`package/msg/Name`) and fields.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TypeDescription {
    /// The full name, as `sensor_msgs/msg/JointState`.
    pub name: &'static str,
    /// The fields, in declaration order.
    pub fields: &'static [Field],
}

impl TypeDescription {
    /// The name DDS and rmw_zenoh use: `sensor_msgs::msg::dds_::JointState_`.
    pub fn dds_name(&self) -> String {
        let mut parts: Vec<&str> = self.name.split('/').collect();
        let last = parts.pop().unwrap_or_default();
        format!("{}::dds_::{last}_", parts.join("::"))
    }

    fn json(&self, out: &mut String) {
        out.push_str("{\"type_name\": ");
        quote(self.name, out);
        out.push_str(", \"fields\": [");
        for (k, f) in self.fields.iter().enumerate() {
            if k > 0 {
                out.push_str(", ");
            }
            out.push_str("{\"name\": ");
            quote(f.name, out);
            out.push_str(&format!(
                ", \"type\": {{\"type_id\": {}, \"capacity\": 0, \"string_capacity\": 0, \"nested_type_name\": ",
                f.ty.id()
            ));
            quote(f.ty.nested(), out);
            out.push_str("}}");
        }
        out.push_str("]}");
    }
}

/// `s` as a JSON string (the names here are ASCII; anything else is
/// escaped the way Python's `json.dumps` does by default).
fn quote(s: &str, out: &mut String) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if c.is_ascii() && !c.is_ascii_control() => out.push(c),
            c => {
                let mut units = [0u16; 2];
                for u in c.encode_utf16(&mut units) {
                    out.push_str(&format!("\\u{u:04x}"));
                }
            }
        }
    }
    out.push('"');
}

/// The REP-2016 hash of `top`, whose nested types (and theirs) are all in
/// `referenced`, in any order.
pub fn type_hash(top: &TypeDescription, referenced: &[&TypeDescription]) -> String {
    let mut refs = referenced.to_vec();
    refs.sort_by_key(|t| t.name);
    refs.dedup_by_key(|t| t.name);
    let mut json = String::from("{\"type_description\": ");
    top.json(&mut json);
    json.push_str(", \"referenced_type_descriptions\": [");
    for (k, t) in refs.iter().enumerate() {
        if k > 0 {
            json.push_str(", ");
        }
        t.json(&mut json);
    }
    json.push_str("]}");
    let digest = Sha256::digest(json.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    format!("RIHS01_{hex}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_published_hashes_of_string_and_joint_state() {
        // Both as rmw_zenoh's design document and a capture of real
        // traffic print them.
        const STRING: TypeDescription = TypeDescription {
            name: "std_msgs/msg/String",
            fields: &[Field {
                name: "data",
                ty: FieldType::String,
            }],
        };
        assert_eq!(
            type_hash(&STRING, &[]),
            "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
        );
        let (top, refs) = <crate::msg::JointState as crate::msg::RosMessage>::description();
        assert_eq!(
            type_hash(&top, &refs.iter().collect::<Vec<_>>()),
            "RIHS01_a13ee3a330e346c9d87b5aa18d24e11690752bd33a0350f11c5882bc9179260e"
        );
        assert_eq!(top.dds_name(), "sensor_msgs::msg::dds_::JointState_");
    }

    #[test]
    fn any_change_of_a_field_changes_the_hash() {
        const A: TypeDescription = TypeDescription {
            name: "p/msg/A",
            fields: &[Field {
                name: "x",
                ty: FieldType::Float64,
            }],
        };
        const B: TypeDescription = TypeDescription {
            name: "p/msg/A",
            fields: &[Field {
                name: "x",
                ty: FieldType::Sequence(&FieldType::Float64),
            }],
        };
        assert_ne!(type_hash(&A, &[]), type_hash(&B, &[]));
        let mut s = String::new();
        quote("é\"", &mut s);
        assert_eq!(s, "\"\\u00e9\\\"\"");
    }
}
