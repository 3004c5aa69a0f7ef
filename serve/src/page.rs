//! The page and its script, embedded at compile time (`include_str!`): nothing is fetched from
//! anywhere else.

use axum::http::header;
use axum::response::{Html, IntoResponse};

/// The page's HTML (with its style).
const INDEX_HTML: &str = include_str!("../assets/index.html");
/// The page's script.
const APP_JS: &str = include_str!("../assets/app.js");

pub(crate) async fn index() -> Html<&'static str> {
    Html(INDEX_HTML)
}

pub(crate) async fn script() -> impl IntoResponse {
    (
        [(header::CONTENT_TYPE, "text/javascript; charset=utf-8")],
        APP_JS,
    )
}
