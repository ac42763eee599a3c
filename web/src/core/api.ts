// REST client: the token (from ?token=, or typed into the status panel) and a client id.

export class ApiError extends Error {
  constructor(
    readonly status: number,
    message: string,
  ) {
    super(message);
  }
}

export class Api {
  token: string;
  readonly clientId: string;
  onError: (message: string) => void = () => undefined;

  constructor() {
    const params = new URLSearchParams(window.location.search);
    this.token = params.get("token") ?? window.localStorage.getItem("nfnav-token") ?? "";
    this.clientId = `web-${Math.random().toString(36).slice(2, 10)}`;
  }

  setToken(token: string): void {
    this.token = token;
    window.localStorage.setItem("nfnav-token", token);
  }

  async call<T>(method: string, path: string, body?: unknown): Promise<T> {
    const headers: Record<string, string> = { "X-Nfnav-Client": this.clientId };
    if (this.token) headers["Authorization"] = `Bearer ${this.token}`;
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
      this.onError(detail);
      throw new ApiError(r.status, detail);
    }
    return (await r.json()) as T;
  }

  // Fire and forget for buttons: failures are shown by onError, never thrown to the page.
  send(method: string, path: string, body?: unknown): void {
    this.call(method, path, body).catch(() => undefined);
  }
}
