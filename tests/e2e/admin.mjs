// An admin's walk (issue 11): sign in → upload a head → drag one landmark → fit → approve →
// publish → from the public site make a greeting with it and play it.
// Usage: node admin.mjs BASE_URL EMAIL PASSWORD HEAD.glb SHOTS_DIR
import { chromium } from "playwright-core";

const [base, email, password, head, shots] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--no-sandbox", "--autoplay-policy=no-user-gesture-required"],
});
const fail = async (msg) => {
  console.error(msg);
  await browser.close();
  process.exit(1);
};
const step = (s) => console.log(`[${((Date.now() - t0) / 1000).toFixed(1)} s] ${s}`);
const t0 = Date.now();
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
  await page.goto(base + "/admin");
  await page.waitForURL(/\/admin\/login/);
  await page.fill('input[name="email"]', email);
  await page.fill('input[name="password"]', password);
  await page.click('button[type="submit"]');
  await page.waitForURL(base + "/admin");
  step("signed in");
  await page.setInputFiles('input[name="file"]', head);
  await page.fill('input[name="name"]', "Lee");
  await page.fill('input[name="licence"]', "CC BY 3.0");
  await page.fill('input[name="attribution"]', "Lee Perry-Smith");
  await page.click("form.upload button");
  await page.waitForURL(/\/admin\/characters\/\d+$/);
  const url = page.url();
  step("uploaded: " + url);
  await page.screenshot({ path: `${shots}/admin-landmarks.png`, fullPage: true });

  // Every dot sits on its point of the picture: data-x/y are percentages of the picture.
  const off = await page.evaluate(() => {
    let worst = 0;
    for (const fig of document.querySelectorAll("figure.view")) {
      const r = fig.querySelector(".view-img").getBoundingClientRect();
      for (const d of fig.querySelectorAll(".dot")) {
        const b = d.getBoundingClientRect();
        const x = r.left + (r.width * parseFloat(d.dataset.x)) / 100;
        const y = r.top + (r.height * parseFloat(d.dataset.y)) / 100;
        worst = Math.max(worst, Math.hypot(b.left + b.width / 2 - x, b.top + b.height / 2 - y));
      }
    }
    return worst;
  });
  if (off > 1.5) await fail(`a landmark dot is drawn ${off.toFixed(1)} px from its point`);

  // Where a dot's centre is on its picture, in CSS pixels (scrolling does not move it).
  const onPicture = (name) =>
    page.evaluate((name) => {
      const fig = document.querySelector('figure[data-view="front"]');
      const r = fig.querySelector(".view-img").getBoundingClientRect();
      const b = fig.querySelector(`.dot[data-name="${name}"]`).getBoundingClientRect();
      return { x: b.left + b.width / 2 - r.left, y: b.top + b.height / 2 - r.top };
    }, name);
  const before = await onPicture("nose_tip");

  // Drag the nose tip a little down on the front view.
  const dot = page.locator('figure[data-view="front"] .dot[data-name="nose_tip"]');
  const box = await dot.boundingBox();
  if (!box) await fail("no nose_tip dot");
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2 + 6, { steps: 4 });
  const t1 = Date.now();
  await page.mouse.up();
  await page.waitForURL(/#landmarks$/);
  await page.waitForFunction(() => {
    const im = document.querySelector("#preview");
    return im && im.complete && im.naturalWidth > 0;
  });
  const dragMs = Date.now() - t1;
  step(`landmark dragged; preview back in ${dragMs} ms`);
  const version = await page.textContent("h1 .hint");
  if (!/version 2/.test(version)) await fail("no new version after the drag: " + version);
  const placed = await page.locator('figure[data-view="front"] .dot.placed[data-name="nose_tip"]').count();
  if (placed !== 1) await fail("the dragged dot is not marked as placed");
  // It lands where it was dropped (it landed ~18 px below the pointer).
  const after = await onPicture("nose_tip");
  const miss = Math.hypot(after.x - before.x, after.y - (before.y + 6));
  if (miss > 3) await fail(`the dragged dot landed ${miss.toFixed(1)} px from the pointer`);

  await page.click("#fit");
  await page.waitForURL(url);
  // The page refreshes itself while the fit runs.
  await page.waitForSelector("#publish", { timeout: 180000 });
  step("fitted");
  await page.screenshot({ path: `${shots}/admin-approval.png`, fullPage: true });
  const talk = await page.evaluate(async () => {
    const v = document.querySelector("#talk");
    v.muted = true;
    await v.play();
    await new Promise((r) => setTimeout(r, 800));
    return { t: v.currentTime, w: v.videoWidth };
  });
  if (!(talk.t > 0.2 && talk.w === 640)) await fail("the test movie does not play: " + JSON.stringify(talk));
  await page.click("#publish");
  await page.waitForSelector("#unpublish");
  step("published");

  // The public site: the new face is offered; a greeting with it plays.
  await page.goto(base + "/categories/birthday?lang=en");
  await page.click(".messages a.button");
  await page.waitForURL(/\/greetings\/new\?message=/);
  const face = page.locator("label.face", { hasText: "Lee" });
  if ((await face.count()) !== 1) await fail("Lee is not in the gallery");
  await face.click();
  await page.check('input[value="mobile"]');
  await page.click('button[type="submit"]');
  await page.waitForURL(/\/greetings\/[0-9a-f]{16}$/);
  await page.waitForSelector("video", { timeout: 180000 });
  const v = await page.evaluate(async () => {
    const el = document.querySelector("video");
    el.muted = true;
    await el.play();
    const t0 = el.currentTime;
    await new Promise((r) => setTimeout(r, 1200));
    return { t0, t1: el.currentTime, w: el.videoWidth };
  });
  if (!(v.t1 > v.t0 && v.w === 320)) await fail("the greeting does not play: " + JSON.stringify(v));
  step("a greeting with Lee plays");
  await page.screenshot({ path: `${shots}/admin-greeting.png` });
  console.log(JSON.stringify({ ok: true, drag_to_preview_ms: dragMs, total_s: (Date.now() - t0) / 1000 }));
} catch (e) {
  await fail(String(e));
}
await browser.close();
