// Mini's tablet page: long-polls the robot for the screen to show, reports taps.
// Plain ES2017, no dependencies. The robot side is drivers/tablet/web.py.
"use strict";

(function () {
  const screen = document.getElementById("screen");
  const status = document.getElementById("status");
  const body = document.body;
  // The pairing token the robot printed: in the page's address, sent with every request.
  const token = new URLSearchParams(window.location.search).get("token") || "";
  const auth = { "X-Mini-Token": token };
  const client = Array.from(crypto.getRandomValues(new Uint8Array(8)), (b) => b.toString(16).padStart(2, "0")).join("");
  let version = null;
  let contentId = 0;
  let failures = 0;

  function el(tag, className, text) {
    const node = document.createElement(tag);
    if (className) node.className = className;
    if (text !== undefined) node.textContent = text; // never innerHTML: content is text
    return node;
  }

  function post(path, payload) {
    payload.client = client;
    return fetch(path, {
      method: "POST",
      headers: Object.assign({ "Content-Type": "application/json" }, auth),
      body: JSON.stringify(payload),
    }).catch(() => {}); // the robot may be restarting; the next screen resynchronises
  }

  function options(list, screenId) {
    const box = el("div", "options");
    list.forEach((text, index) => {
      const button = el("button", "option", text);
      button.type = "button";
      button.dataset.index = String(index);
      button.addEventListener("click", (ev) => {
        ev.stopPropagation();
        box.querySelectorAll(".option").forEach((b) => b.classList.remove("chosen"));
        button.classList.add("chosen");
        post("/api/choice", { content_id: screenId, choice: index }); // the screen the option belongs to
      });
      box.appendChild(button);
    });
    return box;
  }

  function render(s) {
    screen.replaceChildren();
    screen.className = "";
    if (s.title) document.title = s.title;
    if (s.kind === "image" || s.kind === "video") {
      screen.className = "media-screen";
      const media = el(s.kind === "image" ? "img" : "video", "media");
      media.src = s.src + "&token=" + encodeURIComponent(token); // img/video cannot send headers
      if (s.kind === "video") {
        media.autoplay = true;
        media.playsInline = true;
        media.loop = !!s.loop;
        media.addEventListener("canplay", () => {
          // Without --autoplay-policy=no-user-gesture-required, sound needs a tap first: play muted.
          media.play().catch(() => { media.muted = true; media.play().catch(() => {}); });
        }, { once: true });
      } else {
        media.alt = "";
      }
      screen.appendChild(media);
    } else if (s.kind === "text") {
      screen.appendChild(el("p", "text", s.text));
    } else if (s.kind === "menu" || s.kind === "question") {
      screen.appendChild(el("p", "prompt", s.kind === "menu" ? s.prompt : s.question));
      screen.appendChild(options(s.options, s.content_id));
    }
    body.dataset.kind = s.kind;
    body.dataset.contentId = String(s.content_id);
    body.dataset.version = String(s.version);
  }

  // A touch anywhere but on an option: normalised position, origin top-left.
  document.addEventListener("pointerdown", (ev) => {
    if (ev.target instanceof Element && ev.target.closest(".option")) return;
    const x = Math.min(1, Math.max(0, ev.clientX / window.innerWidth));
    const y = Math.min(1, Math.max(0, ev.clientY / window.innerHeight));
    post("/api/touch", { content_id: contentId, x: x, y: y });
  });
  document.addEventListener("contextmenu", (ev) => ev.preventDefault());

  async function loop() {
    for (;;) {
      try {
        const since = version === null ? "" : "&since=" + version;
        const response = await fetch("/api/content?client=" + client + since, { cache: "no-store", headers: auth });
        if (response.status === 401) {
          status.textContent = "Falta el código de Mini / not paired: open the address the robot printed";
        }
        if (!response.ok) throw new Error("HTTP " + response.status);
        const s = await response.json();
        failures = 0;
        status.hidden = true;
        body.dataset.connected = "true";
        if (s.version !== version) {
          version = s.version;
          contentId = s.content_id;
          render(s);
        }
      } catch (err) {
        failures += 1;
        body.dataset.connected = "false";
        status.hidden = false;
        version = null; // after a robot restart, versions start again: take whatever it shows
        await new Promise((r) => setTimeout(r, Math.min(5000, 250 * 2 ** Math.min(failures, 5))));
      }
    }
  }
  loop();
})();
