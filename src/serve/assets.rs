//! The page, embedded in the binary: plain HTML, CSS and JavaScript drawing on canvas
//! and SVG, no front-end build step, no CDN, no external font (it works offline at sea).
use axum::http::header;
use axum::response::IntoResponse;

pub const INDEX_HTML: &str = include_str!("assets/index.html");
pub const APP_JS: &str = include_str!("assets/app.js");
pub const CHARTS_JS: &str = include_str!("assets/charts.js");
pub const STYLE_CSS: &str = include_str!("assets/style.css");

fn asset(mime: &'static str, body: &'static str) -> impl IntoResponse {
    (
        [
            (header::CONTENT_TYPE, mime),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
}

pub async fn index() -> impl IntoResponse {
    asset("text/html; charset=utf-8", INDEX_HTML)
}

pub async fn app_js() -> impl IntoResponse {
    asset("text/javascript; charset=utf-8", APP_JS)
}

pub async fn charts_js() -> impl IntoResponse {
    asset("text/javascript; charset=utf-8", CHARTS_JS)
}

pub async fn style_css() -> impl IntoResponse {
    asset("text/css; charset=utf-8", STYLE_CSS)
}
