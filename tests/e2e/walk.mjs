// A new visitor's walk: home → category → message → character → preview, then the movie plays.
// Usage: node walk.mjs BASE_URL SCREENSHOT.png   (CHROMIUM=/path/to/chromium to override)
import { chromium } from "playwright-core";

const [base, shot] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--no-sandbox", "--autoplay-policy=no-user-gesture-required"],
});
const fail = async (msg) => {
  console.error(msg);
  await browser.close();
  process.exit(1);
};
try {
  const page = await browser.newPage({ viewport: { width: 1000, height: 900 } });
  await page.goto(base + "/");
  await page.click('a[href="/categories/birthday"]');
  await page.waitForURL(/\/categories\/birthday/);
  await page.selectOption("#lang", "en");
  await page.click("form.filter button");
  await page.waitForURL(/lang=en/);
  await page.click(".messages a.button");
  await page.waitForURL(/\/greetings\/new\?message=/);
  await page.click("label.face >> nth=1");
  await page.check('input[value="mobile"]');
  await page.fill('input[name="sender_name"]', "Sam");
  await page.fill('input[name="recipient_name"]', "Mei");
  await page.click('button[type="submit"]');
  await page.waitForURL(/\/greetings\/[0-9a-f]{16}$/);
  const progress = await page.$("progress");
  // The preview reloads itself when the render is done (events or polling).
  await page.waitForSelector("video", { timeout: 150000 });
  const v = await page.evaluate(async () => {
    const el = document.querySelector("video");
    el.muted = true;
    await el.play();
    const t0 = el.currentTime;
    await new Promise((r) => setTimeout(r, 1500));
    return { readyState: el.readyState, t0, t1: el.currentTime, w: el.videoWidth, h: el.videoHeight };
  });
  await page.screenshot({ path: shot, fullPage: true });
  console.log(JSON.stringify({ ...v, sawProgress: progress !== null, url: page.url() }));
  if (!(v.readyState >= 3 && v.t1 > v.t0)) await fail("the video does not play: " + JSON.stringify(v));
  await browser.close();
} catch (e) {
  await fail(String(e));
}
