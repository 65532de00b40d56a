// The dashboard's section links (index.html's header nav): each link is shown only while the section it leads
// to is on the page (not hidden, nor inside a hidden part), so a clinician without the admin right never sees
// "Accounts", and "This patient" appears once a patient is open. Followed with a MutationObserver on the
// `hidden` attributes of the page, since index.js and its panels show and hide sections in many places.

function shown(element) {
  for (let e = element; e; e = e.parentElement) if (e.hidden) return false;
  return true;
}

export function followSections(nav, root = document.body) {
  const links = [...nav.querySelectorAll("a[href^='#']")];
  // set only what changes: setting `hidden` again to the same value is a mutation too, and would call this
  // again, for ever
  const set = (element, hidden) => {
    if (element.hidden !== hidden) element.hidden = hidden;
  };
  const update = () => {
    for (const link of links) {
      const target = document.getElementById(link.getAttribute("href").slice(1));
      set(link, !(target && shown(target)));
    }
    set(nav, links.every((link) => link.hidden));
  };
  new MutationObserver(update).observe(root, { attributes: true, attributeFilter: ["hidden"], subtree: true });
  update();
}
