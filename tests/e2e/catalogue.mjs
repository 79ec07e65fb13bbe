// An editor's walk (issue 14): sign in → create a category → write a Cantonese message from
// text → add two expression key frames → preview → publish → on the public site, make a
// greeting of it, watch it play, and send it. Then a message from a recorded voice and one from
// a performer's clip, through the upload forms, each reviewed with what the page says of it.
// Usage: node catalogue.mjs BASE_URL EMAIL PASSWORD SHOTS_DIR [VOICE_FILE|-] [CLIP.mp4|-]
import { chromium } from "playwright-core";

const [base, email, password, shots, voiceFile, clipFile] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--no-sandbox", "--autoplay-policy=no-user-gesture-required"],
});
const fail = async (msg) => {
  console.error(msg);
  await browser.close();
  process.exit(1);
};
const t0 = Date.now();
const step = (s) => console.log(`[${((Date.now() - t0) / 1000).toFixed(1)} s] ${s}`);
const TEXT = "恭喜你畢業！前程似錦！";
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
  await page.goto(base + "/admin/login");
  await page.fill('input[name="email"]', email);
  await page.fill('input[name="password"]', password);
  await page.click('button[type="submit"]');
  await page.waitForURL(base + "/admin");
  step("signed in");

  await page.goto(base + "/admin/categories");
  await page.fill('input[name="slug"]', "graduation");
  await page.fill('input[name="title"]', "Graduation");
  await page.fill('input[name="blurb"]', "For the ones who made it");
  await page.click("#create-category");
  await page.waitForURL(/\/admin\/categories/);
  if ((await page.locator('input[name="slug"][value="graduation"]').count()) !== 1)
    await fail("the new category is not listed");
  step("category made");

  await page.goto(base + "/admin/messages");
  await page.selectOption('form[action="/admin/messages/text"] select[name="category"]', "graduation");
  await page.fill('form[action="/admin/messages/text"] textarea[name="text"]', TEXT);
  const yue = await page.$eval('form[action="/admin/messages/text"] select[name="voice"]', (s) =>
    [...s.options].find((o) => / \(yue\)$/.test(o.textContent))?.value,
  );
  if (!yue) await fail("no Cantonese voice offered");
  await page.selectOption('form[action="/admin/messages/text"] select[name="voice"]', yue);
  await page.click("#speak");
  // The speech page refreshes itself until the review page takes over.
  await page.waitForURL(/\/admin\/messages\/\d+$/, { timeout: 60000 });
  const review = page.url();
  step("spoken: " + review);

  // Two key frames in the blank rows.
  const rows = page.locator("form.keys tbody tr");
  const n = await rows.count();
  const blank = [rows.nth(n - 2), rows.nth(n - 1)];
  await blank[0].locator('input[name="t"]').fill("0.2");
  await blank[0].locator('select[name="expression"]').selectOption("happiness");
  await blank[0].locator('input[name="intensity"]').fill("0.7");
  await blank[1].locator('input[name="t"]').fill("1.6");
  await blank[1].locator('select[name="expression"]').selectOption("surprise");
  await blank[1].locator('input[name="intensity"]').fill("0.9");
  await page.click("#save-keys");
  await page.waitForURL(/#timeline$/);
  const version = await page.textContent("h1 .hint");
  if (!/version 2/.test(version)) await fail("saving the keys made no new version: " + version);
  const times = await page.$$eval('form.keys input[name="t"]', (xs) => xs.map((x) => x.value).filter((v) => v));
  if (times.length < 2) await fail("the key frames are not listed: " + JSON.stringify(times));
  step("key frames saved: " + times.join(", "));

  await page.click("#make-preview");
  try {
    await page.waitForSelector("#preview-video", { timeout: 120000 });
  } catch (e) {
    const health = await (await fetch(base + "/healthz")).text();
    const html = await page.evaluate(() => document.querySelector("section#preview")?.outerHTML);
    await fail("no preview: " + page.url() + " " + html + " " + health);
  }
  const pv = await page.evaluate(async () => {
    const v = document.querySelector("#preview-video");
    v.muted = true;
    await v.play();
    await new Promise((r) => setTimeout(r, 700));
    return { t: v.currentTime, w: v.videoWidth };
  });
  if (!(pv.t > 0.2 && pv.w > 0)) await fail("the preview does not play: " + JSON.stringify(pv));
  step("preview plays");
  await page.screenshot({ path: `${shots}/catalogue-review.png`, fullPage: true });

  await page.click("#publish");
  await page.waitForSelector(".state.published");
  step("published");

  // The public site lists it (its cache holds for a second); a greeting of it plays and is sent.
  let found = 0;
  for (let i = 0; i < 20 && !found; i++) {
    await page.goto(base + "/categories/graduation?lang=yue");
    found = await page.locator(".messages a.button").count();
    if (!found) await page.waitForTimeout(300);
  }
  if (!found) await fail("the message is not on the public category page");
  await page.click(".messages a.button");
  await page.waitForURL(/\/greetings\/new\?message=/);
  await page.locator("label.face").first().click();
  await page.check('input[value="mobile"]');
  await page.click('button[type="submit"]');
  await page.waitForURL(/\/greetings\/[0-9a-f]{16}$/);
  await page.waitForSelector("video", { timeout: 180000 });
  const v = await page.evaluate(async () => {
    const el = document.querySelector("video");
    el.muted = true;
    await el.play();
    const t0 = el.currentTime;
    await new Promise((r) => setTimeout(r, 1000));
    return { t0, t1: el.currentTime, w: el.videoWidth };
  });
  if (!(v.t1 > v.t0 && v.w === 320)) await fail("the greeting does not play: " + JSON.stringify(v));
  step("the greeting plays");
  await page.fill('#send input[name="to"]', "mei@example.org");
  await page.fill('#send input[name="from_name"]', "Ed");
  await page.click('#send button[type="submit"]');
  await page.waitForSelector("#sent li", { timeout: 30000 });
  const sent = await page.textContent("#sent");
  if (!/mei@example\.org/.test(sent)) await fail("no delivery listed: " + sent);
  step("sent: " + sent.trim());
  await page.screenshot({ path: `${shots}/catalogue-greeting.png`, fullPage: true });

  // A recorded voice with its text, into the new category.
  if (voiceFile && voiceFile !== "-") {
    await page.goto(base + "/admin/messages");
    await page.selectOption('#voice-form select[name="category"]', "graduation");
    await page.setInputFiles('#voice-form input[name="file"]', voiceFile);
    await page.fill('#voice-form textarea[name="text"]', "Happy birthday to you, my dear friend. I hope this year brings you joy.");
    await page.click("#upload-voice");
    await page.waitForURL(/\/admin\/messages\/\d+$/, { timeout: 60000 });
    const note = await page.textContent("#made-note");
    if (!/were aligned/.test(note)) await fail("the voice review does not say it was aligned: " + note);
    step("recorded voice aligned: " + note.slice(0, 80));
    await page.screenshot({ path: `${shots}/catalogue-voice.png`, fullPage: true });
  }
  // A performer's clip.
  if (clipFile && clipFile !== "-") {
    await page.goto(base + "/admin/messages");
    await page.selectOption('#video-form select[name="category"]', "graduation");
    await page.setInputFiles('#video-form input[name="file"]', clipFile);
    await page.click("#upload-video");
    await page.waitForURL(/\/admin\/messages\/\d+$/, { timeout: 240000 });
    const ov = await page.evaluate(async () => {
      const v = document.querySelector("#overlay");
      await v.play();
      await new Promise((r) => setTimeout(r, 700));
      const im = document.querySelector("#analysis-plot");
      return { t: v.currentTime, w: v.videoWidth, plot: im && im.naturalWidth };
    });
    if (!(ov.t > 0.2 && ov.w > 0 && ov.plot > 0)) await fail("the clip's overlay or plot is missing: " + JSON.stringify(ov));
    step("clip analysed; overlay plays, plot shown");
    await page.screenshot({ path: `${shots}/catalogue-video.png`, fullPage: true });
  }
  console.log(JSON.stringify({ ok: true, total_s: (Date.now() - t0) / 1000 }));
} catch (e) {
  await fail(String(e));
}
await browser.close();
