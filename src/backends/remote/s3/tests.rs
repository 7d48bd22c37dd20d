//! Unit tests of `s3.rs`.
use super::*;

#[test]
fn reads_fields_of_s3_answers() {
    let xml = "<?xml version=\"1.0\"?><Error><Code>SignatureDoesNotMatch</Code><Message>x</Message></Error>";
    assert_eq!(xml::field(xml, "Code"), Some("SignatureDoesNotMatch"));
    assert_eq!(xml::field(xml, "UploadId"), None);
    assert_eq!(xml::escape("\"e&t\""), "&quot;e&amp;t&quot;");
}
