//! A character's file taken in: the upload form, a new version from its page, and both
//! through the API.

use super::page::home_with;
use super::*;

/// The upload form (multipart: name, licence, attribution, file), CSRF in the query.
pub(in crate::web) async fn upload_form(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    headers: HeaderMap,
    Query(q): Query<CsrfQuery>,
    mut form: Multipart,
) -> Result<Response, AppError> {
    signed.check(&s, &q.csrf, &headers)?;
    let mut meta = UploadMeta::default();
    let tmp = temp_upload(&s).await?;
    let mut got_file = 0u64;
    let result: Result<(), AppError> = async {
        while let Some(field) = form
            .next_field()
            .await
            .map_err(|e| Error::BadRequest(format!("The form did not arrive whole: {e}.")))?
        {
            match field.name().unwrap_or("") {
                "file" => {
                    got_file = upload::stream_to(tmp.path(), field, s.max_character_bytes).await?;
                }
                name @ ("name" | "licence" | "attribution") => {
                    let name = name.to_string();
                    let v = upload::small_text(field).await?;
                    let v: String = v.chars().take(1000).collect();
                    match name.as_str() {
                        "name" => meta.name = v,
                        "licence" => meta.licence = v,
                        _ => meta.attribution = v,
                    }
                }
                _ => {}
            }
        }
        Ok(())
    }
    .await;
    if let Err(e) = result {
        if e.status == StatusCode::PAYLOAD_TOO_LARGE {
            return home_with(&s, &signed, e.message, e.status).await;
        }
        return Err(e);
    }
    if got_file == 0 {
        return home_with(
            &s,
            &signed,
            "Choose a .glb, .gltf or .vrm file to upload.".into(),
            StatusCode::UNPROCESSABLE_ENTITY,
        )
        .await;
    }
    match characters::upload(
        &s.ctx.store,
        &who(&signed, ip),
        tmp,
        meta,
        s.max_character_bytes,
    )
    .await
    {
        Ok(u) => Ok(Redirect::to(&format!("/admin/characters/{}", u.id)).into_response()),
        Err(Error::Invalid(m)) => home_with(&s, &signed, m, StatusCode::UNPROCESSABLE_ENTITY).await,
        Err(e) => Err(e.into()),
    }
}

/// A new file for a character from its page (multipart `file`, CSRF in the query).
pub(in crate::web) async fn replace_form(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    headers: HeaderMap,
    Query(q): Query<CsrfQuery>,
    mut form: Multipart,
) -> Result<Response, AppError> {
    signed.check(&s, &q.csrf, &headers)?;
    let tmp = temp_upload(&s).await?;
    let mut n = 0;
    let got: Result<(), AppError> = async {
        while let Some(field) = form
            .next_field()
            .await
            .map_err(|e| Error::BadRequest(format!("The form did not arrive whole: {e}.")))?
        {
            if field.name() == Some("file") {
                n = upload::stream_to(tmp.path(), field, s.max_character_bytes).await?;
            }
        }
        Ok(())
    }
    .await;
    got?;
    if n == 0 {
        return Err(AppError::new(
            StatusCode::UNPROCESSABLE_ENTITY,
            "Choose a .glb, .gltf or .vrm file to upload.",
        ));
    }
    characters::replace_file(
        &s.ctx.store,
        &who(&signed, ip),
        id,
        tmp,
        s.max_character_bytes,
    )
    .await?;
    Ok(Redirect::to(&format!("/admin/characters/{id}")).into_response())
}

/// A new file for a character through the API (the body, like the first upload).
pub(in crate::web) async fn replace_api(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Path(id): Path<i64>,
    body: Body,
) -> Result<Json<serde_json::Value>, AppError> {
    let tmp = body_to_temp(&s, body, "The request has no body: send the file itself.").await?;
    characters::replace_file(
        &s.ctx.store,
        &who(&signed, ip),
        id,
        tmp,
        s.max_character_bytes,
    )
    .await?;
    let c = characters::get(&s.ctx.store, id).await?;
    Ok(Json(detail(&s, &c)))
}

/// The JSON upload: the file as the body, the rest in the query.
pub(in crate::web) async fn upload_api(
    State(s): State<AppState>,
    ClientIp(ip): ClientIp,
    Extension(signed): Extension<Signed>,
    Query(meta): Query<UploadMeta>,
    body: Body,
) -> Result<(StatusCode, Json<serde_json::Value>), AppError> {
    let tmp = body_to_temp(
        &s,
        body,
        "The request has no body: send the .glb, .gltf or .vrm file itself.",
    )
    .await?;
    let u = characters::upload(
        &s.ctx.store,
        &who(&signed, ip),
        tmp,
        meta,
        s.max_character_bytes,
    )
    .await?;
    Ok((
        StatusCode::CREATED,
        Json(serde_json::json!({
            "id": u.id,
            "state": "draft",
            "report": u.report,
            "url": format!("{}/api/v1/admin/characters/{}", s.ctx.public_url, u.id),
        })),
    ))
}
