//! The crate's one error type.

/// Why a USD file could not be turned into a scene. Every message is one line that
/// starts with the file, then (when known) the prim and the attribute:
/// `scene.usda: /World/Mesh: faceVertexIndices: index 7 out of range for 4 points`.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum UsdError {
    /// The file could not be opened or read (missing, a directory, no permission).
    #[error("{file}: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    /// The file (or a layer it brings in) is not valid USD: empty, garbage, truncated,
    /// or it made the USD reader fail.
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    /// A prim's data is present but not usable (bad indices, mismatched counts, NaN).
    #[error("{file}: {prim}: {attribute}: {message}")]
    Invalid { file: String, prim: String, attribute: String, message: String },
    /// Valid USD that streak cannot render (for example topology that changes over
    /// time). Unsupported prim *types* are warnings in [`LoadReport`](crate::LoadReport)
    /// instead.
    #[error("{file}: {prim}: {message}")]
    Unsupported { file: String, prim: String, message: String },
    /// [`LoadOptions::camera`](crate::LoadOptions::camera) names no usable camera.
    #[error("{file}: {prim}: {message}")]
    Camera { file: String, prim: String, message: String },
}

impl UsdError {
    /// The file the error is about, as it was given to [`load`](crate::load).
    #[must_use]
    pub fn file(&self) -> &str {
        match self {
            Self::Io { file, .. }
            | Self::Parse { file, .. }
            | Self::Invalid { file, .. }
            | Self::Unsupported { file, .. }
            | Self::Camera { file, .. } => file,
        }
    }

    /// The prim the error is about, when there is one.
    #[must_use]
    pub fn prim(&self) -> Option<&str> {
        match self {
            Self::Invalid { prim, .. } | Self::Unsupported { prim, .. } | Self::Camera { prim, .. } => Some(prim),
            Self::Io { .. } | Self::Parse { .. } => None,
        }
    }
}

/// Folds a multi-line message (anyhow chains, openusd diagnostics) onto one line.
pub(crate) fn one_line(message: &str) -> String {
    let mut out = String::with_capacity(message.len());
    for (i, line) in message.lines().map(str::trim).filter(|l| !l.is_empty()).enumerate() {
        if i > 0 {
            out.push_str("; ");
        }
        out.push_str(line);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_are_one_line_and_name_the_location() {
        let e = UsdError::Invalid {
            file: "scene.usda".into(),
            prim: "/World/Mesh".into(),
            attribute: "faceVertexIndices".into(),
            message: "index 7 out of range for 4 points".into(),
        };
        assert_eq!(e.to_string(), "scene.usda: /World/Mesh: faceVertexIndices: index 7 out of range for 4 points");
        assert_eq!(e.prim(), Some("/World/Mesh"));
        assert_eq!(one_line("a\n  b\n\nc"), "a; b; c");
    }
}
