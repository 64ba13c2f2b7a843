//! Decoding `fmuResourceLocation`, a percent-encoded file URI (RFC 8089), into a directory.

use std::path::PathBuf;

/// The local directory named by a resource location such as
/// `file:///home/me/my%20models/resources/`.
///
/// Accepts `file:///p`, `file://localhost/p` and `file:/p`; a plain absolute path is taken as
/// it is (some importers pass one). On Windows a drive letter follows the slash
/// (`file:///C:/Users/me/resources` is `C:/Users/me/resources`), and a plain `C:\...` path is
/// taken as it is. Anything else is an error saying why.
pub fn resource_dir(location: &str) -> Result<PathBuf, String> {
    resource_dir_on(location, cfg!(windows))
}

/// `X:` followed by a separator or nothing: a Windows drive.
fn drive_path(p: &str) -> bool {
    let b = p.as_bytes();
    b.len() >= 2
        && b[0].is_ascii_alphabetic()
        && b[1] == b':'
        && (b.len() == 2 || b[2] == b'/' || b[2] == b'\\')
}

/// [`resource_dir`] with Windows' drive letters (`windows`) or without.
fn resource_dir_on(location: &str, windows: bool) -> Result<PathBuf, String> {
    if windows && drive_path(location) {
        return Ok(PathBuf::from(location));
    }
    let path = if let Some(rest) = strip_prefix_ci(location, "file:") {
        if let Some(after) = rest.strip_prefix("//") {
            // An authority: empty or "localhost" means this machine.
            let slash = after.find('/').unwrap_or(after.len());
            let host = &after[..slash];
            if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
                return Err(format!(
                    "resource location {location:?} names host {host:?}; only local files are supported"
                ));
            }
            &after[slash..]
        } else {
            rest
        }
    } else if location.starts_with('/') {
        return Ok(PathBuf::from(location));
    } else {
        return Err(format!(
            "resource location {location:?} is not a file URI (expected file:///path)"
        ));
    };
    if !path.starts_with('/') {
        return Err(format!(
            "resource location {location:?} has no absolute path"
        ));
    }
    let path = path.split(['?', '#']).next().unwrap_or_default();
    let decoded =
        percent_decode(path).map_err(|e| format!("resource location {location:?}: {e}"))?;
    match decoded.strip_prefix('/') {
        Some(drive) if windows && drive_path(drive) => Ok(PathBuf::from(drive)),
        _ => Ok(PathBuf::from(decoded)),
    }
}

fn strip_prefix_ci<'a>(s: &'a str, prefix: &str) -> Option<&'a str> {
    let head = s.get(..prefix.len())?;
    head.eq_ignore_ascii_case(prefix)
        .then(|| &s[prefix.len()..])
}

/// Decodes `%XX` escapes; the result must be UTF-8.
pub fn percent_decode(s: &str) -> Result<String, String> {
    let bytes = s.as_bytes();
    let mut out = Vec::with_capacity(bytes.len());
    let mut i = 0;
    while i < bytes.len() {
        if bytes[i] == b'%' {
            let hex = bytes
                .get(i + 1..i + 3)
                .and_then(|h| std::str::from_utf8(h).ok())
                .and_then(|h| u8::from_str_radix(h, 16).ok())
                .ok_or_else(|| format!("bad percent escape at byte {i}"))?;
            out.push(hex);
            i += 3;
        } else {
            out.push(bytes[i]);
            i += 1;
        }
    }
    let text = String::from_utf8(out).map_err(|_| "the decoded path is not UTF-8".to_string())?;
    if text.contains('\0') {
        return Err("the decoded path contains a NUL byte".into());
    }
    Ok(text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decodes_the_usual_forms() {
        let want = PathBuf::from("/home/me/my models/resources/");
        for uri in [
            "file:///home/me/my%20models/resources/",
            "file://localhost/home/me/my%20models/resources/",
            "FILE:///home/me/my%20models/resources/",
            "file:/home/me/my%20models/resources/",
        ] {
            assert_eq!(resource_dir(uri).as_ref(), Ok(&want), "{uri}");
        }
        assert_eq!(
            resource_dir("file:///tmp/a%25b%C3%A9").unwrap(),
            PathBuf::from("/tmp/a%bé")
        );
        assert_eq!(
            resource_dir("/plain/path").unwrap(),
            PathBuf::from("/plain/path")
        );
    }

    #[test]
    fn windows_drive_letters_follow_the_slash() {
        let want = PathBuf::from("C:/Users/me/my models/resources");
        for uri in [
            "file:///C:/Users/me/my%20models/resources",
            "file://localhost/C:/Users/me/my%20models/resources",
            "file:/C:/Users/me/my%20models/resources",
            "file:///C%3A/Users/me/my%20models/resources",
        ] {
            assert_eq!(resource_dir_on(uri, true).as_ref(), Ok(&want), "{uri}");
        }
        assert_eq!(
            resource_dir_on(r"Z:\work\resources", true).unwrap(),
            PathBuf::from(r"Z:\work\resources")
        );
        // Elsewhere "/C:/x" is a path like any other, and "C:\x" no absolute path.
        assert_eq!(
            resource_dir_on("file:///C:/x", false).unwrap(),
            PathBuf::from("/C:/x")
        );
        assert!(resource_dir_on(r"C:\x", false).is_err());
        assert_eq!(
            resource_dir_on("file:///home/me/r", true).unwrap(),
            PathBuf::from("/home/me/r")
        );
    }

    #[test]
    fn rejects_what_it_cannot_open() {
        for (uri, needle) in [
            ("http://example.invalid/r", "not a file URI"),
            ("file://server/share/r", "host"),
            ("file:///tmp/%zz", "percent escape"),
            ("file:///tmp/%4", "percent escape"),
            ("file:///tmp/%FF", "UTF-8"),
            ("file:///tmp/%00", "NUL"),
            ("file:relative", "absolute"),
            ("", "not a file URI"),
        ] {
            let err = resource_dir(uri).unwrap_err();
            assert!(err.contains(needle), "{uri}: {err}");
        }
    }
}
