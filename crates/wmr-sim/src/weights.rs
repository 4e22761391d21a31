//! TEMP stand-in
#![allow(missing_docs)]
pub fn load(p: &std::path::Path) -> Result<wmr_core::control::nn::NnWeights, crate::error::InputError> {
    Err(crate::error::InputError::one(p.display().to_string(), crate::error::InputIssue::new("", "", "todo")))
}
