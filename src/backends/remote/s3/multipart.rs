//! Objects above the part size go up as an S3 multipart upload: created, sent in parts (up
//! to the remote's `transfers` at once, each signed with its own SHA-256), then completed; a failed upload is aborted, and
//! S3 shows the object only once it completes.

use std::fs::File;
use std::path::Path;

use ureq::SendBody;

use super::S3Remote;
use crate::backends::remote::sigv4::{self, EMPTY_SHA256};
use crate::backends::remote::xml;
use crate::backends::remote::{RemoteError, parallel};

impl S3Remote {
    pub(super) fn put_multipart(
        &self,
        name: &str,
        from: &Path,
        len: u64,
    ) -> Result<(), RemoteError> {
        let created = self.answer(
            "start the upload of",
            name,
            self.request("POST", name, &[("uploads", String::new())], EMPTY_SHA256)
                .header("content-length", 0)
                .body(SendBody::none()),
        )?;
        if created.status != 200 {
            return Err(self.status_error("start the upload of", name, &created));
        }
        let upload_id = xml::field(&created.body, "UploadId")
            .ok_or_else(|| {
                self.object_error("start the upload of", name, "no UploadId in the answer")
            })?
            .to_string();
        let result = self.upload_parts(name, from, len, &upload_id);
        if result.is_err() {
            // Best effort: an upload left open is invisible, and bucket lifecycle rules
            // (AbortIncompleteMultipartUpload) clear what a killed client leaves.
            let _ = self.answer(
                "abort the upload of",
                name,
                self.request(
                    "DELETE",
                    name,
                    &[("uploadId", upload_id.clone())],
                    EMPTY_SHA256,
                )
                .header("content-length", 0)
                .body(SendBody::none()),
            );
        }
        result
    }

    fn upload_parts(
        &self,
        name: &str,
        from: &Path,
        len: u64,
        upload_id: &str,
    ) -> Result<(), RemoteError> {
        // (number, offset, length) of each part; up to `parts_at_once` go up together, each
        // from a handle of its own.
        let ranges: Vec<(u32, u64, u64)> = (0..len.div_ceil(self.part_size))
            .map(|k| {
                let offset = k * self.part_size;
                let number = u32::try_from(k + 1).expect("S3 allows 10,000 parts");
                (number, offset, self.part_size.min(len - offset))
            })
            .collect();
        let sent = parallel::each(&ranges, self.parts_at_once, |&(number, offset, n)| {
            let mut file =
                File::open(from).map_err(|e| self.object_error("read", name, &e.to_string()))?;
            let q = [
                ("partNumber", number.to_string()),
                ("uploadId", upload_id.to_string()),
            ];
            let a = self.put_range(name, &q, &mut file, offset, n, from)?;
            if a.status != 200 {
                return Err(self.status_error("write", name, &a));
            }
            a.etag
                .ok_or_else(|| self.object_error("write", name, "a part's answer has no ETag"))
        });
        let mut parts = String::new();
        for (&(number, ..), etag) in ranges.iter().zip(sent) {
            let etag = etag.expect("every part was sent unless one failed, which returns")?;
            parts.push_str(&format!(
                "<Part><PartNumber>{number}</PartNumber><ETag>{}</ETag></Part>",
                xml::escape(&etag)
            ));
        }
        let body = format!("<CompleteMultipartUpload>{parts}</CompleteMultipartUpload>");
        let sha = sigv4::sha256_hex(body.as_bytes());
        let done = self.answer(
            "complete the upload of",
            name,
            self.request("POST", name, &[("uploadId", upload_id.to_string())], &sha)
                .header("content-length", body.len())
                .body(SendBody::from_reader(&mut body.as_bytes())),
        )?;
        // S3 may answer 200 and still report an error in the body.
        if done.status != 200 || done.body.contains("<Error>") {
            return Err(self.status_error("complete the upload of", name, &done));
        }
        Ok(())
    }
}
