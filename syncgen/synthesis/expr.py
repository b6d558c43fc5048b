"""A safe expression language for task functions h(q): text in, a CasADi SX expression out.

Nothing is ever evaluated as Python: a hand-written tokenizer feeds a recursive-descent parser of a
small whitelisted grammar, loosest to tightest binding:

    expr  := term (('+' | '-') term)*                   left-associative
    term  := unary (('*' | '/') unary)*                 left-associative
    unary := ('+' | '-')* power                         -q1^2 = -(q1^2)
    power := atom [('^' | '**') unary]                  right-associative: 2^3^2 = 2^9, 2^-1 = 0.5
    atom  := NUMBER | NAME | FUNCTION '(' expr (',' expr)* ')' | '(' expr ')'

NUMBER: 12, 1.5, .5, 1e-3 (finite). NAME: an axis (an SX symbol) or a constant (inlined as a number).
FUNCTION: one of FUNCTIONS, with exactly its number of arguments. Every rejection is a SpecError that
names the offending token and its 1-based column in the expression.
"""

from __future__ import annotations

import math
import re
from typing import NamedTuple

import casadi

from ..errors import SpecError

MAX_LENGTH = 2000      # characters
MAX_TOKENS = 1000
MAX_DEPTH = 32         # nested parentheses, calls and exponents
MAX_EXPONENT = 64.0    # magnitude of a constant exponent

FUNCTIONS = {"sin": (casadi.sin, 1), "cos": (casadi.cos, 1), "tan": (casadi.tan, 1), "exp": (casadi.exp, 1),
             "log": (casadi.log, 1), "sqrt": (casadi.sqrt, 1), "atan2": (casadi.atan2, 2), "abs": (casadi.fabs, 1)}

# A number-like lexeme runs on over letters, digits and dots (and a sign right after an 'e') so that
# '1e', '1.2.3' and '0x1f' are one malformed number, not a number followed by something else.
_TOKEN = re.compile(r"(?P<space>[ \t\r\n]+)"
                    r"|(?P<num>(?:[0-9]|\.[0-9])(?:[0-9A-Za-z_.]|(?<=[eE])[+-])*)"
                    r"|(?P<name>[^\W\d]\w*)"          # any Unicode word, so that a non-ASCII name is rejected whole
                    r"|(?P<op>\*\*|[-+*/^(),])")
_NUMBER = re.compile(r"(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")


class _Token(NamedTuple):
    kind: str      # 'num', 'name', 'op', 'end', or 'bad' (text: the error message)
    text: str
    pos: int       # 0-based offset in the expression
    value: float = 0.0


def _at(tok: _Token) -> str:
    text = tok.text if len(tok.text) <= 24 else tok.text[:20] + "..."
    return f"{text!r} at column {tok.pos + 1}"


def _tokenize(text: str) -> list[_Token]:
    """The tokens of `text`, then an 'end' token; or, at the first lexical problem, a 'bad' token whose
    text is the message, so that the parser reports problems in the order it meets them."""
    tokens, pos = [], 0
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if m is None:
            hint = "; expressions are ASCII" if not text[pos].isascii() else ""
            return tokens + [_Token("bad", f"unexpected character {text[pos]!r} at column {pos + 1}{hint}", pos)]
        tok, pos = _Token(m.lastgroup, m.group(), pos), m.end()
        if tok.kind == "space":
            continue
        if len(tokens) == MAX_TOKENS:
            return tokens + [_Token("bad", f"more than {MAX_TOKENS} tokens: {_at(tok)} is one too many", tok.pos)]
        if tok.kind == "name" and not tok.text.isascii():
            return tokens + [_Token("bad", f"name {_at(tok)} is not ASCII", tok.pos)]
        if tok.kind == "num":
            if not _NUMBER.fullmatch(tok.text):
                return tokens + [_Token("bad", f"malformed number {_at(tok)}", tok.pos)]
            tok = tok._replace(value=float(tok.text))
            if not math.isfinite(tok.value):
                return tokens + [_Token("bad", f"number {_at(tok)} is not finite", tok.pos)]
        tokens.append(tok)
    return tokens + [_Token("end", "", len(text))]


class _Parser:
    def __init__(self, text, tokens, symbols, constants, fail):
        self.text, self.toks, self.fail = text, tokens, fail
        self.names = {**symbols, **{k: casadi.SX(float(v)) for k, v in constants.items()}}
        self.i = self.depth = 0

    def peek(self) -> _Token:
        if self.toks[self.i].kind == "bad":
            raise self.fail(self.toks[self.i].text)
        return self.toks[self.i]

    def take(self) -> _Token:
        self.i += 1
        return self.toks[self.i - 1]

    def unexpected(self):
        tok = self.peek()
        if tok.kind == "end":
            raise self.fail(f"unexpected end of expression after {_at(self.toks[self.i - 1])}")
        raise self.fail(f"unexpected {_at(tok)}")

    def enter(self, tok: _Token):
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.fail(f"nesting deeper than {MAX_DEPTH} levels: {_at(tok)}")

    def span(self, i0: int) -> str:
        last = self.toks[self.i - 1]
        return self.text[self.toks[i0].pos:last.pos + len(last.text)]

    def finite(self, x, i0: int):
        """`x`, the expression of tokens i0.., unless constant folding made it infinite or NaN."""
        if x.is_constant() and not math.isfinite(float(x)):
            raise self.fail(f"{self.span(i0)!r} at column {self.toks[i0].pos + 1} evaluates to "
                            f"{float(x)}, not a finite number")
        return x

    def expr(self):
        i0, x = self.i, self.term()
        while self.peek().text in ("+", "-"):
            op, y = self.take(), self.term()
            x = self.finite(x + y if op.text == "+" else x - y, i0)
        return x

    def term(self):
        i0, x = self.i, self.unary()
        while self.peek().text in ("*", "/"):
            k, op, y = self.i + 1, self.take(), self.unary()
            if op.text == "/" and y.is_zero():
                raise self.fail(f"division by zero: {_at(op)} divides by {self.span(k)!r}")
            x = self.finite(x * y if op.text == "*" else x / y, i0)
        return x

    def unary(self):
        signs = []
        while self.peek().text in ("+", "-"):
            signs.append(self.take().text)
        x = self.power()
        return -x if signs.count("-") % 2 else x

    def power(self):
        i0, x = self.i, self.atom()
        if self.peek().text not in ("^", "**"):
            return x
        self.enter(self.take())
        j0, y = self.i, self.unary()
        self.depth -= 1
        if y.is_constant() and not abs(float(y)) <= MAX_EXPONENT:
            raise self.fail(f"exponent {self.span(j0)!r} at column {self.toks[j0].pos + 1} is {float(y):g}: a "
                            f"constant exponent must be at most {MAX_EXPONENT:g} in magnitude")
        return self.finite(x ** y, i0)

    def atom(self):
        tok = self.peek()
        if tok.kind == "num":
            self.take()
            return casadi.SX(tok.value)
        if tok.text == "(":
            self.enter(self.take())
            x = self.expr()
            self.close(tok)
            return x
        if tok.kind != "name":
            self.unexpected()
        self.take()
        called = self.toks[self.i].text == "("   # not peek(): a name is judged before what follows it
        if tok.text in FUNCTIONS:
            if not called:
                raise self.fail(f"function {_at(tok)} is used as a value; call it, as {tok.text}(...)")
            return self.call(tok)
        if tok.text in self.names:
            if called:
                raise self.fail(f"{_at(tok)} is not a function; functions: {', '.join(FUNCTIONS)}")
            return self.names[tok.text]
        if called:
            raise self.fail(f"unknown function {_at(tok)}; functions: {', '.join(FUNCTIONS)}")
        raise self.fail(f"unknown name {_at(tok)}; names: {', '.join(self.names) or '(none)'}")

    def close(self, opening: _Token):
        if self.peek().kind == "end":
            raise self.fail(f"unbalanced parentheses: '(' at column {opening.pos + 1} is never closed")
        if self.peek().text != ")":
            self.unexpected()
        self.take()
        self.depth -= 1

    def call(self, name: _Token):
        fn, arity = FUNCTIONS[name.text]
        i0, opening = self.i - 1, self.take()
        self.enter(opening)
        args = [] if self.peek().text == ")" else [self.expr()]
        while self.peek().text == ",":
            self.take()
            args.append(self.expr())
        self.close(opening)
        if len(args) != arity:
            raise self.fail(f"{_at(name)} takes {arity} argument{'s' * (arity > 1)}, got {len(args)}")
        return self.finite(fn(*args), i0)


def parse(text: str, symbols: dict[str, "casadi.SX"], constants: dict[str, float], path: str, *,
          line: int | None = None, source: str = "") -> "casadi.SX":
    """Parse `text` (one task coordinate) into an SX expression of the `symbols` (axis names -> scalar SX)
    and `constants` (name -> float, inlined as numbers). Raises SpecError(path=path, line=line, source=source)
    with a message that names the offending token and its column."""
    assert not set(symbols) & set(constants), "a name is both an axis and a constant"

    def fail(message: str) -> SpecError:
        return SpecError(message, path=path, line=line, source=source)

    if not isinstance(text, str):
        raise fail(f"expected an expression string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise fail(f"expression is {len(text)} characters long, more than {MAX_LENGTH}: "
                   f"{text[MAX_LENGTH:MAX_LENGTH + 10]!r} at column {MAX_LENGTH + 1} is beyond the limit")
    tokens = _tokenize(text)
    if tokens[0].kind == "end":
        raise fail("empty expression at column 1" if not text else "expression is only whitespace, at column 1")
    parser = _Parser(text, tokens, symbols, constants, fail)
    x = parser.expr()
    if parser.peek().text == ")":
        raise fail(f"unbalanced parentheses: ')' at column {parser.peek().pos + 1} has no matching '('")
    if parser.peek().kind != "end":
        parser.unexpected()
    return x
