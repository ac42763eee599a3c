// REST client: a client id on every request. The token never lives in the page: opening
// /?token=T makes the server set it as an HttpOnly, SameSite=Strict cookie and redirect to /,
// and the browser sends that cookie with every request, the websocket and the 3D view.

export class ApiError extends Error {
  constructor(
    readonly status: number,
    message: string,
  ) {
    super(message);
  }
}

export class Api {
  readonly clientId: string;
  onError: (message: string) => void = () => undefined;

  constructor() {
    this.clientId = `web-${Math.random().toString(36).slice(2, 10)}`;
  }

  // A token typed into the status panel: the server turns it into the cookie (one reload).
  signIn(token: string): void {
    window.location.assign(`/?token=${encodeURIComponent(token)}`);
  }

  // `quiet`: a refusal is only thrown (a panel that shows it itself), not told to onError.
  async call<T>(method: string, path: string, body?: unknown, opts: { quiet?: boolean } = {}): Promise<T> {
    const headers: Record<string, string> = { "X-Nfnav-Client": this.clientId };
    if (body !== undefined) headers["Content-Type"] = "application/json";
    const init: RequestInit = { method, headers };
    if (body !== undefined) init.body = JSON.stringify(body);
    const r = await fetch(path, init);
    if (!r.ok) {
      let detail = r.statusText;
      try {
        const j = (await r.json()) as { detail?: unknown };
        detail = typeof j.detail === "string" ? j.detail : JSON.stringify(j.detail);
      } catch {
        // keep the status text
      }
      if (!opts.quiet) this.onError(detail);
      throw new ApiError(r.status, detail);
    }
    return (await r.json()) as T;
  }

  // Fire and forget for buttons: failures are shown by onError, never thrown to the page.
  send(method: string, path: string, body?: unknown): void {
    this.call(method, path, body).catch(() => undefined);
  }
}
