"""Accounts: who am I, change your own password; clinicians list the accounts; clinicians with the admin right
create accounts (patients, services, clinicians) and change them: deactivate (its tokens fail at once),
reactivate, the admin right, a password reset (to be changed at the next login). Every change is in the audit
trail (app/store/audit_trail.py)."""

from __future__ import annotations

import contextlib
from typing import Annotated

from fastapi import APIRouter, Depends, Path, status
from fastapi.security import OAuth2PasswordBearer
from pydantic import BaseModel, ConfigDict, Field

from app.api.deps import AdminUser, ClinicianUser, ContextDep, CurrentUser, DbDep, user_from_token
from app.core.errors import InvalidInput, NotAuthenticated
from app.core.passwords import MIN_CHARS, password_problem
from app.core.security import hash_password, verify_password
from app.models.ids import ID_TEXT, MAX_ID
from app.models.users import UserCreate, UserPublic, UserUpdate
from app.store import users
from app.store.bootstrap import INITIAL_PASSWORD_FILE
from app.store.tables import User

router = APIRouter(prefix="/api/users", tags=["users"])


class PasswordChange(BaseModel):
    model_config = ConfigDict(extra="forbid")

    current_password: str = Field(min_length=1, max_length=1024)
    new_password: str = Field(
        min_length=MIN_CHARS, max_length=1024,
        description=f"at least {MIN_CHARS} characters, not a common or easily guessed one",
    )  # fmt: skip


_token = OAuth2PasswordBearer(tokenUrl="/api/auth/token", auto_error=False)


def _user_changing_password(context: ContextDep, db: DbDep, token: Annotated[str | None, Depends(_token)]) -> User:
    """The token's user, also while they must still change the password the server made (nowhere else)."""
    return user_from_token(context, db, token, password_change_pending_ok=True)


UserChangingPassword = Annotated[User, Depends(_user_changing_password)]


@router.get("/me", response_model=UserPublic)
def read_me(user: CurrentUser) -> UserPublic:
    return users.to_public(user)


@router.put("/me/password", status_code=status.HTTP_204_NO_CONTENT)
def change_password(data: PasswordChange, user: UserChangingPassword, context: ContextDep, db: DbDep) -> None:
    """Change your own password (the only route open to an account that must still replace the one-time password
    of the first start). Tokens issued before stop working: log in again with the new password."""
    if not verify_password(data.current_password, user.password_hash):
        raise NotAuthenticated("the current password is wrong")
    problem = password_problem(data.new_password, user.username)
    if problem is None and data.new_password == data.current_password:
        problem = "the new password must differ from the current one"
    if problem:
        raise InvalidInput(f"new_password: {problem}", field="body.new_password")
    user.password_hash = hash_password(data.new_password)
    if user.must_change_password:
        user.must_change_password = False
        if user.username == context.settings.admin_username:
            with contextlib.suppress(FileNotFoundError):  # the one-time password is no longer worth keeping
                (context.settings.data_dir / INITIAL_PASSWORD_FILE).unlink()
    db.commit()


@router.get("", response_model=list[UserPublic])
def list_users(_: ClinicianUser, db: DbDep) -> list[UserPublic]:
    return [users.to_public(u) for u in users.list_users(db)]


@router.post("", response_model=UserPublic, status_code=status.HTTP_201_CREATED)
def create_user(data: UserCreate, _: AdminUser, db: DbDep) -> UserPublic:
    """A new account (clinicians with the admin right)."""
    return users.to_public(users.create_user(db, data))


UserId = Annotated[int, ID_TEXT, Path(ge=1, le=MAX_ID, description="account id")]


@router.patch(
    "/{user_id}", response_model=UserPublic, responses={409: {"description": "your own account: not deactivated"}}
)
def update_user(user_id: UserId, data: UserUpdate, admin: AdminUser, db: DbDep) -> UserPublic:
    """Change an account (clinicians with the admin right), only the fields given: `{"active": false}`
    deactivates it (its tokens fail at once, REST and WebSocket; it cannot log in), `{"active": true}`
    reactivates it, `is_admin` gives or takes the admin right (clinician accounts), `password` resets the
    password to a temporary one that the account must change at its next login (its tokens fail at once). You
    cannot deactivate your own account, take your own admin right or reset your own password (409)."""
    return users.to_public(users.update_user(db, users.get_user(db, user_id), data, admin))
