//! Browsing: categories, languages, messages, the gallery.

use super::{Ctx, Error, Result};
use crate::store::{Category, CharacterRow, Language, MessageRow};

/// A category page's content.
pub struct CategoryView {
    /// The category.
    pub category: Category,
    /// Languages with messages.
    pub languages: Vec<Language>,
    /// The filter in effect (empty: all).
    pub lang: String,
    /// Its messages in that language.
    pub messages: Vec<MessageRow>,
    /// For each message, the same greeting in other languages: (message id, language code).
    pub also: Vec<Vec<(i64, String)>>,
}

/// Every category.
pub async fn categories(ctx: &Ctx) -> Result<Vec<Category>> {
    Ok(ctx.store.categories().await?)
}

/// One category with its messages, optionally in one language.
pub async fn category(ctx: &Ctx, slug: &str, lang: Option<&str>) -> Result<CategoryView> {
    let category = ctx
        .store
        .category(slug)
        .await?
        .ok_or_else(|| Error::NotFound(format!("There is no category `{slug}`.")))?;
    let lang = lang.filter(|l| !l.is_empty());
    let messages = ctx.store.messages(Some(slug), lang).await?;
    let languages = ctx.store.languages().await?;
    let mut also = Vec::with_capacity(messages.len());
    for m in &messages {
        also.push(ctx.store.translations(m.id).await?);
    }
    Ok(CategoryView {
        category,
        languages,
        lang: lang.unwrap_or_default().to_string(),
        messages,
        also,
    })
}

/// Published messages, filtered.
pub async fn messages(
    ctx: &Ctx,
    category: Option<&str>,
    lang: Option<&str>,
) -> Result<Vec<MessageRow>> {
    let category = category.filter(|c| !c.is_empty());
    if let Some(c) = category {
        if ctx.store.category(c).await?.is_none() {
            return Err(Error::NotFound(format!("no category `{c}`")));
        }
    }
    Ok(ctx
        .store
        .messages(category, lang.filter(|l| !l.is_empty()))
        .await?)
}

/// The gallery.
pub async fn characters(ctx: &Ctx) -> Result<Vec<CharacterRow>> {
    Ok(ctx.store.characters().await?)
}

/// What the "new greeting" page needs: the message and the gallery.
pub async fn new_greeting(
    ctx: &Ctx,
    message: Option<&str>,
) -> Result<(MessageRow, Vec<CharacterRow>)> {
    let id: i64 = message
        .and_then(|m| m.parse().ok())
        .ok_or_else(|| Error::BadRequest("Pick a message first (?message=ID).".into()))?;
    let m = ctx
        .store
        .message(id)
        .await?
        .filter(|m| m.state == crate::domain::MessageState::Published)
        .ok_or_else(|| Error::NotFound(format!("There is no message {id}.")))?;
    Ok((m, ctx.store.characters().await?))
}
