//! Categories: the list, create, rename (the old slug redirects), reorder, hide, and the
//! thumbnail, rendered or uploaded; by form and by API.

use super::*;

#[derive(Template)]
#[template(path = "admin/categories.html")]
struct CategoriesPage {
    who: String,
    csrf: String,
    categories: Vec<CategoryAdminRow>,
    /// (id, category slug, text) of every message, for the thumbnail choice.
    messages: Vec<(i64, String, String)>,
    characters: Vec<(i64, String)>,
    error: String,
}

pub(in crate::web) async fn categories_page(
    State(s): State<AppState>,
    Extension(signed): Extension<Signed>,
) -> Result<Response, AppError> {
    categories_with(&s, &signed, String::new(), StatusCode::OK).await
}

pub(in crate::web) async fn categories_with(
    s: &AppState,
    signed: &Signed,
    error: String,
    status: StatusCode,
) -> Result<Response, AppError> {
    let page = CategoriesPage {
        who: signed.admin.email.clone(),
        csrf: signed.csrf(s),
        categories: s.ctx.store.all_categories().await?,
        messages: s
            .ctx
            .store
            .all_messages()
            .await?
            .into_iter()
            .map(|m| (m.id, m.category, m.text.chars().take(50).collect()))
            .collect(),
        characters: s
            .ctx
            .store
            .characters()
            .await?
            .into_iter()
            .map(|c| (c.id, c.name))
            .collect(),
        error,
    };
    Ok((status, Html(page.render()?)).into_response())
}

#[derive(Deserialize)]
pub(in crate::web) struct CategoryForm {
    csrf: String,
    slug: String,
    title: String,
    #[serde(default)]
    blurb: String,
}

pub(in crate::web) async fn category_create(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    headers: HeaderMap,
    f: Result<Form<CategoryForm>, FormRejection>,
) -> Result<Response, AppError> {
    let f = form(f)?;
    signed.check(&s, &f.csrf, &headers)?;
    match editorial::create_category(&s.ctx.store, &who(&signed, ip), &f.slug, &f.title, &f.blurb)
        .await
    {
        Ok(_) => {
            s.pages.clear();
            Ok(Redirect::to("/admin/categories").into_response())
        }
        Err(e @ (crate::app::Error::Invalid(_) | crate::app::Error::Conflict(_))) => {
            categories_with(&s, &signed, e.to_string(), StatusCode::UNPROCESSABLE_ENTITY).await
        }
        Err(e) => Err(e.into()),
    }
}

pub(in crate::web) async fn category_update(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    headers: HeaderMap,
    f: Result<Form<CategoryForm>, FormRejection>,
) -> Result<Response, AppError> {
    let f = form(f)?;
    signed.check(&s, &f.csrf, &headers)?;
    match editorial::update_category(
        &s.ctx.store,
        &who(&signed, ip),
        id,
        &f.slug,
        &f.title,
        &f.blurb,
    )
    .await
    {
        Ok(()) => {
            s.pages.clear();
            Ok(Redirect::to("/admin/categories").into_response())
        }
        Err(e @ (crate::app::Error::Invalid(_) | crate::app::Error::Conflict(_))) => {
            categories_with(&s, &signed, e.to_string(), StatusCode::UNPROCESSABLE_ENTITY).await
        }
        Err(e) => Err(e.into()),
    }
}

#[derive(Deserialize)]
pub(in crate::web) struct ThumbForm {
    csrf: String,
    message: i64,
    character: i64,
}

pub(in crate::web) async fn category_thumb(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    headers: HeaderMap,
    f: Result<Form<ThumbForm>, FormRejection>,
) -> Result<Response, AppError> {
    let f = form(f)?;
    signed.check(&s, &f.csrf, &headers)?;
    match editorial::category_thumb(
        &s.ctx.store,
        &s.ctx.jobs,
        &who(&signed, ip),
        id,
        f.message,
        f.character,
    )
    .await
    {
        Ok(_) => {
            s.pages.clear();
            Ok(Redirect::to("/admin/categories").into_response())
        }
        Err(e @ crate::app::Error::Invalid(_)) => {
            categories_with(&s, &signed, e.to_string(), StatusCode::UNPROCESSABLE_ENTITY).await
        }
        Err(e) => Err(e.into()),
    }
}

pub(in crate::web) async fn category_action(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(p): Path<IdAction>,
    headers: HeaderMap,
    f: Result<Form<CsrfForm>, FormRejection>,
) -> Result<Response, AppError> {
    let f = form(f)?;
    signed.check(&s, &f.csrf, &headers)?;
    editorial::category_action(&s.ctx.store, &who(&signed, ip), p.id, &p.action).await?;
    s.pages.clear();
    Ok(Redirect::to("/admin/categories").into_response())
}

#[derive(Deserialize)]
pub(in crate::web) struct CategoryJson {
    slug: String,
    title: String,
    #[serde(default)]
    blurb: String,
}

pub(in crate::web) async fn category_api(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    body: Result<Json<CategoryJson>, axum::extract::rejection::JsonRejection>,
) -> Result<(StatusCode, Json<serde_json::Value>), AppError> {
    let Json(b) = body.map_err(|e| AppError::new(StatusCode::BAD_REQUEST, e.body_text()))?;
    let id =
        editorial::create_category(&s.ctx.store, &who(&signed, ip), &b.slug, &b.title, &b.blurb)
            .await?;
    s.pages.clear();
    Ok((
        StatusCode::CREATED,
        Json(serde_json::json!({"id": id, "slug": b.slug})),
    ))
}
