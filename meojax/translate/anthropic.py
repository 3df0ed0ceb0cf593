"""A translator backed by Anthropic's Messages API (paper 4.2: the LLM writes the MEO program).

Each request sends the fixed system prompt (marked for prompt caching) and one user message with
the instruction, the context string, the facts about the motion, the session's motions and its
whole history. The reply's program is taken from its ```meo block (or the whole text) and handed to
`feedback`, which parses and checks it; a rejected program goes back to the model with the error,
at most `max_tries` times in all. A reply of one line `UNDO` / `GO BACK TO motion_K` (going back
with no edit, which no program can say) raises `NavigationRequest` for the session to handle. A
reply `CANNOT: ...` / `NEAREST: ...` (the request, or a clause of it, is beyond MEO) raises
`DeclinedRequest`, a `TranslationError` whose one-line message says what cannot be done and the
nearest thing that can; it is an answer, so it gets no repair round. The reply is only ever parsed,
never executed, and never kept with the API key in it.

Transport failures (no connection, timeout, rate limit, overload, server error) are retried by the
SDK (`max_retries`), then reported as a one-line `TranslationError`. The API key never appears in
an error message, a repr or an attempt.
"""

from __future__ import annotations

import os
import re
from typing import Any

import anthropic

from meojax.errors import MeojaxError, TranslationError

from .base import DeclinedRequest, Feedback, NavigationRequest, TranslationRequest
from .prompt import FENCE, decline_of, navigation_of, repair_message, system_prompt, user_message

DEFAULT_MODEL = "claude-sonnet-4-5"
"""The model used when none is given."""

DEFAULT_MAX_TOKENS = 2048
"""Room for a program with a comment line before each statement."""

API_KEY_VARIABLE = "ANTHROPIC_API_KEY"
BASE_URL_VARIABLE = "ANTHROPIC_BASE_URL"

_FENCED = re.compile(r"```[ \t]*([A-Za-z0-9_+-]*)[^\n]*\n(.*?)(?:```|\Z)", re.DOTALL)
_MESSAGE_LIMIT = 300  # characters of quoted text (an instruction, an error) in one-line messages


def extract_program(reply: str) -> str:
    """The program in a reply: its first ```meo block, else its first unlabelled fenced block,
    else the whole text. Never executed: the caller only parses it."""
    blocks = [(label.lower(), body) for label, body in _FENCED.findall(reply)]
    for wanted in (FENCE, ""):
        for label, body in blocks:
            if label == wanted:
                return body.strip() + "\n"
    return reply.strip() + "\n"


class AnthropicTranslator:
    """Turns instructions into MEO programs with a Claude model.

    model: None = `DEFAULT_MODEL`. api_key: None = the ANTHROPIC_API_KEY environment variable.
    base_url: None = ANTHROPIC_BASE_URL, else the SDK's default (https://api.anthropic.com).
    max_tries: programs asked for per instruction, the first included, before giving up.
    timeout: seconds per HTTP request. max_retries: the SDK's retries of a failed request.
    """

    def __init__(self, model: str | None = None, api_key: str | None = None,
                 base_url: str | None = None, max_tries: int = 3, timeout: float = 60.0,
                 max_retries: int = 2, max_tokens: int = DEFAULT_MAX_TOKENS):
        if max_tries < 1:
            raise ValueError(f"max_tries must be at least 1, got {max_tries}")
        self.model = model or DEFAULT_MODEL
        self.base_url = base_url or os.environ.get(BASE_URL_VARIABLE) or None
        self.max_tries = int(max_tries)
        self.timeout = float(timeout)
        self.max_retries = int(max_retries)
        self.max_tokens = int(max_tokens)
        self.__api_key = api_key or os.environ.get(API_KEY_VARIABLE) or None
        self.__client: anthropic.Anthropic | None = None

    def __repr__(self) -> str:  # never the key
        base_url = _without_userinfo(self.base_url) if self.base_url else None  # nor a password in it
        return (f"AnthropicTranslator(model={self.model!r}, base_url={base_url!r}, "
                f"max_tries={self.max_tries}, timeout={self.timeout:g}, "
                f"max_retries={self.max_retries})")

    # The protocol ----------------------------------------------------------------------------

    def translate(self, request: TranslationRequest, feedback: Feedback) -> str:
        """Ask the model for a program until `feedback` accepts one (at most `max_tries`).

        Raises NavigationRequest when the model answers that the user only asks to go back,
        DeclinedRequest (a TranslationError) when it answers that MEO cannot express the request,
        and TranslationError when it gives no valid program; each error has `.attempts`: every
        (program, error) before it."""
        client = self._client()
        messages: list[dict[str, Any]] = [{"role": "user", "content": user_message(request)}]
        attempts: list[tuple[str, str]] = []
        for _ in range(self.max_tries):
            reply = self._redact(self._ask(client, messages, attempts))  # a reply may quote the key
            declined = decline_of(reply)
            if declined is not None:  # an answer, not a mistake: no repair round
                raise self._declined(*declined, attempts)
            going_back, target = navigation_of(reply)
            if going_back:
                if target is None or target in request.names:
                    raise NavigationRequest(target, request.instruction)
                program = reply.strip() + "\n"
                error = (f"there is no {target} to go back to: the session has "
                         f"{', '.join(request.names)}")
            else:
                program = extract_program(reply)
                error = self._judge(program, feedback)
            if error is None:
                return program
            attempts.append((program, error))
            # the conversation goes back to the API (and into the SDK's debug log): never the key
            messages += [{"role": "assistant", "content": reply or "(empty reply)"},
                         {"role": "user", "content": self._redact(repair_message(error))}]
        tries = "try" if self.max_tries == 1 else "tries"
        raise self._error(
            f"the model ({self.model}) gave no valid program for {_quoted(request.instruction)} "
            f"in {self.max_tries} {tries}; last error: {_clip(attempts[-1][1])} (rephrase the "
            "instruction, or write the program by hand)",
            attempts,
        )

    # Helpers ---------------------------------------------------------------------------------

    def _client(self) -> anthropic.Anthropic:
        if self.__api_key is None:
            raise self._error(f"no Anthropic API key: set the {API_KEY_VARIABLE} environment "
                              "variable (or pass api_key=), or use the offline translator", [])
        if self.__client is None:
            self.__client = anthropic.Anthropic(api_key=self.__api_key, base_url=self.base_url,
                                                timeout=self.timeout, max_retries=self.max_retries)
        return self.__client

    def _ask(self, client: anthropic.Anthropic, messages: list[dict[str, Any]],
             attempts: list[tuple[str, str]]) -> str:
        """One Messages API call -> the reply's text. A failure becomes a TranslationError, raised
        outside the `except` so that the SDK's exception (which holds the request, headers
        included) is neither chained nor kept."""
        try:
            response = client.messages.create(
                model=self.model,
                max_tokens=self.max_tokens,
                system=[{"type": "text", "text": system_prompt(),
                         "cache_control": {"type": "ephemeral"}}],
                messages=messages,
            )
        except anthropic.AnthropicError as error:
            problem = self._describe(error)
        else:
            return "".join(block.text for block in response.content
                           if getattr(block, "type", None) == "text")
        raise self._error(problem, attempts)

    def _describe(self, error: anthropic.AnthropicError) -> str:
        """A one-line account of an API failure: what happened and what to do."""
        where = _without_userinfo(self.base_url or "https://api.anthropic.com")
        retried = (f" (after {self.max_retries} {'retry' if self.max_retries == 1 else 'retries'})"
                   if self.max_retries else "")
        if isinstance(error, anthropic.APITimeoutError):
            return (f"the Anthropic API at {where} did not answer within the {self.timeout:g} s "
                    f"timeout{retried}: check the network and {BASE_URL_VARIABLE}, or try later "
                    "with a longer timeout")
        if isinstance(error, anthropic.APIConnectionError):
            return (f"could not connect to the Anthropic API at {where}{retried}: check "
                    f"{BASE_URL_VARIABLE} and the network, or try later")
        if isinstance(error, anthropic.APIStatusError):
            status = error.status_code
            said = _clip(getattr(error, "api_message", None) or "")
            said = f" ({said})" if said else ""
            if status == 529 or getattr(error, "type", None) == "overloaded_error":
                return (f"the Anthropic API is overloaded (HTTP {status}){retried}{said}: try "
                        "again later")
            if isinstance(error, anthropic.RateLimitError):
                return (f"the Anthropic API refused the request for the rate limit (HTTP 429)"
                        f"{retried}{said}: wait a minute and try again")
            if isinstance(error, anthropic.InternalServerError) or status >= 500:
                return (f"the Anthropic API failed with a server error (HTTP {status}){retried}"
                        f"{said}: try again later")
            if isinstance(error, (anthropic.AuthenticationError, anthropic.PermissionDeniedError)):
                return (f"the Anthropic API refused the API key (HTTP {status}){said}: check "
                        f"{API_KEY_VARIABLE}")
            if isinstance(error, anthropic.NotFoundError):
                return (f"the Anthropic API at {where} has no such endpoint or model "
                        f"{self.model!r} (HTTP 404){said}: check the model name and "
                        f"{BASE_URL_VARIABLE}")
            return f"the Anthropic API refused the request (HTTP {status}){said}"
        return f"the Anthropic API call failed: {_clip(str(error))}"

    @staticmethod
    def _judge(program: str, feedback: Feedback) -> str | None:
        try:
            error = feedback(program)
        except MeojaxError as problem:  # a feedback that raises instead of returning
            error = str(problem) or type(problem).__name__
        return None if error is None else str(error)

    def _error(self, message: str, attempts: list[tuple[str, str]]) -> TranslationError:
        """A TranslationError with a one-line message and the attempts so far, without the key."""
        error = TranslationError(self._redact(_one_line(message)))
        error.attempts = [(self._redact(program), self._redact(problem))
                          for program, problem in attempts]
        return error

    def _declined(self, cannot: str, nearest: str, attempts: list[tuple[str, str]]) -> DeclinedRequest:
        """The DeclinedRequest for a decline reply (each part clipped), with the attempts before it."""
        error = DeclinedRequest(self._redact(_clip(cannot)), self._redact(_clip(nearest)))
        error.attempts = [(self._redact(program), self._redact(problem))
                          for program, problem in attempts]
        return error

    def _redact(self, text: str) -> str:
        key = self.__api_key
        if key and key in text:
            text = text.replace(key, "[API key]")
        return text


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _clip(text: str) -> str:
    text = _one_line(text)
    return text if len(text) <= _MESSAGE_LIMIT else text[:_MESSAGE_LIMIT - 3] + "..."


def _without_userinfo(url: str) -> str:
    """`url` without any `user:password@` part."""
    return re.sub(r"(?<=://)[^/@]*@", "", url)


def _quoted(text: str) -> str:
    return f"'{_clip(text)}'"
