//! `#[export]`: the one shape of every function of btr's C interface (`capi/src/ffi/`).
//!
//! On an `extern "C"` function, it runs the body through `crate::ffi::call` under the
//! function's own name: inside the panic boundary (a panic never unwinds into C), with
//! the name in every message the body records, and with `?` in the body. What the body
//! evaluates to follows from the declared return type:
//!
//! - `btr_status`: a `Result<btr_status, Failed>`; a failure returns the status it
//!   recorded with its message, a panic `BTR_ERROR_PANIC`;
//! - any other type `T` (a count, a probability, a flag, a pointer, nothing): an
//!   `Option<T>`; `None` (a NULL object, an index out of range) and a panic return the
//!   type's neutral value (0, NaN, NULL, nothing: `crate::ffi::Neutral`).
//!
//! The function stays an ordinary item with its attributes, its signature and its
//! documentation, as cbindgen (which does not expand macros) reads it for the header.

use proc_macro::TokenStream;
use quote::quote;
use syn::{parse_macro_input, parse_quote, ItemFn, ReturnType, Type};

/// The function's body, run as an export of the C interface (see the crate's docs).
#[proc_macro_attribute]
pub fn export(attribute: TokenStream, item: TokenStream) -> TokenStream {
    if !attribute.is_empty() {
        let attribute = proc_macro2::TokenStream::from(attribute);
        return syn::Error::new_spanned(attribute, "#[export] takes no arguments")
            .to_compile_error()
            .into();
    }
    let mut function = parse_macro_input!(item as ItemFn);
    let is_c = function
        .sig
        .abi
        .as_ref()
        .is_some_and(|abi| abi.name.as_ref().is_some_and(|name| name.value() == "C"));
    if !is_c {
        return syn::Error::new_spanned(&function.sig, "#[export] is for `extern \"C\"` functions")
            .to_compile_error()
            .into();
    }
    let name = function.sig.ident.to_string();
    let body_type = match &function.sig.output {
        ReturnType::Type(_, returned) if is_status(returned) => {
            quote!(::core::result::Result<#returned, crate::ffi::Failed>)
        }
        ReturnType::Type(_, returned) => quote!(::core::option::Option<#returned>),
        ReturnType::Default => quote!(::core::option::Option<()>),
    };
    let body = &function.block;
    *function.block = parse_quote!({
        crate::ffi::call(#name, move || -> #body_type #body)
    });
    quote!(#function).into()
}

/// Whether the type is spelled `btr_status` (the C interface's status codes).
fn is_status(returned: &Type) -> bool {
    match returned {
        Type::Path(path) => path
            .path
            .segments
            .last()
            .is_some_and(|segment| segment.ident == "btr_status"),
        _ => false,
    }
}
